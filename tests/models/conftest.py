"""Tiny START models and synthetic batches for the model tests, on one thread (the machine is shared)."""

from __future__ import annotations

import pytest

torch = pytest.importorskip(
    "torch"
)  # the learning stage's extra: without it these tests are reported skipped

from signnav.models import StartConfig, StartInputs, StartModel, start_config  # noqa: E402

torch.set_num_threads(1)

TINY = {
    "image_height": 32,
    "image_width": 32,
    "cnn_channels": (8, 16),
    "patch_cells": 2,
    "hidden_size": 32,
    "spatial_depth": 2,
    "spatial_heads": 2,
    "temporal_depth": 2,
    "temporal_heads": 2,
    "history_length": 3,
    "hint_channels": (8, 16),
    "hint_size": 16,
}


@pytest.fixture(autouse=True)
def _seeded():
    """Every test builds its models from the same seed, whatever order the tests run in."""
    torch.manual_seed(0)


@pytest.fixture
def tiny_config():
    """A factory of tiny configs (32 x 32 frames, a 4 x 4 patch grid, D = 32, k = 3) with fields changed."""

    def make(**overrides) -> StartConfig:
        return start_config("small", **{**TINY, **overrides})

    return make


def random_inputs(config: StartConfig, batch: int, length: int, seed: int = 0, lengths=None) -> StartInputs:
    """Random frames of the config's sizes, about half with a visible hint; ``lengths`` pads episodes."""
    g = torch.Generator().manual_seed(seed)
    h, w, c = config.image_height, config.image_width, config.hint_size
    visible = torch.rand(batch, length, generator=g) > 0.5
    mask = torch.ones(batch, length, dtype=torch.bool)
    if lengths is not None:
        mask = torch.arange(length)[None] < torch.as_tensor(lengths)[:, None]
    prev = torch.randint(0, 4, (batch, length), generator=g)
    prev[:, 0] = 4
    return StartInputs(
        rgb=torch.randint(0, 256, (batch, length, 3, h, w), generator=g, dtype=torch.uint8),
        depth=torch.rand(batch, length, 1, h, w, generator=g) * config.max_depth,
        hint=torch.randint(0, 256, (batch, length, 3, c, c), generator=g, dtype=torch.uint8),
        hint_box=torch.rand(batch, length, 5, generator=g) * visible[..., None],
        hint_visible=visible,
        prev_action=prev,
        mask=mask,
    )


@pytest.fixture
def make_inputs():
    """``random_inputs(config, batch, length, seed=0, lengths=None)``."""
    return random_inputs


@pytest.fixture
def make_model():
    """A model in eval mode whose action head's last layer is scaled up, so that its logits are of order 1
    (about 0.01 at initialisation) and a tolerance of 1e-4 on them means something."""

    def make(config: StartConfig) -> StartModel:
        model = StartModel(config).eval()
        with torch.no_grad():
            model.head[-1].weight.mul_(100.0)
        return model

    return make
