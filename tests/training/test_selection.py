"""Choosing the model on val_seen: the scores of a policy whatever the number of workers."""

from __future__ import annotations

from pathlib import Path

import pytest

torch = pytest.importorskip("torch")  # the learning stage's extra

from tests.conftest import TINY_MODEL  # noqa: E402

from signnav.env.config import sim_config  # noqa: E402
from signnav.models import StartModel, start_config  # noqa: E402
from signnav.training.selection import score_policy  # noqa: E402


def test_val_seen_scores_are_the_same_in_two_workers_as_here(tiny_dataset: Path, tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = StartModel(start_config("small", **TINY_MODEL))
    sim = sim_config(width=32, height=32, crop_size=16)
    here = score_policy(model, str(tiny_dataset), "val_seen", 4, sim, seed=0, workers=1, scratch=tmp_path)
    two = score_policy(model, str(tiny_dataset), "val_seen", 4, sim, seed=0, workers=2, scratch=tmp_path)
    assert here == two
    assert here["episodes"] == 4 and 0.0 <= here["spl"] <= here["sr"] <= 1.0
    assert model.training  # handed back ready to train
    assert list(tmp_path.iterdir()) == []  # the checkpoint the workers loaded is gone


def test_a_policy_that_stops_at_once_scores_nothing(tiny_dataset: Path, tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = StartModel(start_config("small", **TINY_MODEL))
    with torch.no_grad():  # the action head always says STOP (action 0)
        head = model.head[-1]
        head.weight.zero_()
        head.bias.copy_(torch.tensor([10.0, 0.0, 0.0, 0.0]))
    sim = sim_config(width=32, height=32, crop_size=16)
    scores = score_policy(model, str(tiny_dataset), "val_seen", 3, sim, workers=1, scratch=tmp_path)
    assert scores["sr"] == 0.0 and scores["spl"] == 0.0 and scores["distance_left_m"] > 1.0
