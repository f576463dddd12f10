"""Choosing the model on val_seen: the scores of a policy whatever the number of workers."""

from __future__ import annotations

from pathlib import Path

import pytest

torch = pytest.importorskip("torch")  # the learning stage's extra

from signnav.env.config import sim_config  # noqa: E402
from signnav.models import StartModel, start_config  # noqa: E402
from signnav.training.selection import score_policy  # noqa: E402

TINY = dict(
    image_height=32,
    image_width=32,
    cnn_channels=[8, 16],
    hidden_size=32,
    spatial_depth=1,
    spatial_heads=2,
    temporal_depth=1,
    temporal_heads=2,
    history_length=3,
    hint_channels=[8, 16],
    hint_size=16,
)


def test_val_seen_scores_are_the_same_in_two_workers_as_here(tiny_dataset: Path, tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = StartModel(start_config("small", **TINY))
    sim = sim_config(width=32, height=32, crop_size=16)
    here = score_policy(model, str(tiny_dataset), "val_seen", 4, sim, seed=0, workers=1, scratch=tmp_path)
    two = score_policy(model, str(tiny_dataset), "val_seen", 4, sim, seed=0, workers=2, scratch=tmp_path)
    assert here == two
    assert here["episodes"] == 4 and 0.0 <= here["spl"] <= here["sr"] <= 1.0
    assert model.training  # handed back ready to train
    assert list(tmp_path.iterdir()) == []  # the checkpoint the workers loaded is gone


def test_a_policy_that_stops_at_once_scores_nothing(tiny_dataset: Path, tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = StartModel(start_config("small", **TINY))
    with torch.no_grad():  # the action head always says STOP (action 0)
        head = model.head[-1]
        head.weight.zero_()
        head.bias.copy_(torch.tensor([10.0, 0.0, 0.0, 0.0]))
    sim = sim_config(width=32, height=32, crop_size=16)
    scores = score_policy(model, str(tiny_dataset), "val_seen", 3, sim, workers=1, scratch=tmp_path)
    assert scores["sr"] == 0.0 and scores["spl"] == 0.0 and scores["distance_left_m"] > 1.0
