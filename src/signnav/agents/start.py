"""START as an agent: a trained checkpoint run step by step, its history kept between steps.

    agent = make_agent("start", checkpoint="checkpoints/start-small.safetensors")
    agent.reset("Radiology")
    action = agent.act(observation)

Each frame is encoded once; the last k states are kept (:meth:`signnav.models.StartModel.step`), so a step
costs one frame's encoding and one pass of the temporal transformer. The agent sees only what a robot would
(the destination's name and the observations; the hint is already the destination's row). It takes the
most likely action (greedy), as the paper's evaluation does. The environment must render at the model's
image size (``image_width``): ``signnav eval`` does so; a hint crop larger than the model's is scaled down
to it. ``bf16=True`` runs a copy of the model with bfloat16 weights (see :mod:`signnav.models.policy`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from signnav.errors import SignnavError

DEFAULT_CHECKPOINT = Path(__file__).resolve().parents[3] / "checkpoints" / "start-small.safetensors"


class StartAgent:
    """A START policy from a checkpoint (default: the project's trained ``small`` one)."""

    privileged = False

    def __init__(
        self,
        checkpoint: str | os.PathLike[str] | None = None,
        threads: int | None = None,
        bf16: bool = False,
    ) -> None:
        import torch

        from signnav.models import load_checkpoint
        from signnav.models.policy import StartPolicy

        path = Path(checkpoint) if checkpoint is not None else DEFAULT_CHECKPOINT
        if not path.is_file():
            raise SignnavError(f"{path}: no such START checkpoint (train one with signnav train)")
        if threads is not None:
            torch.set_num_threads(int(threads))
        self.model, self.extra = load_checkpoint(path)
        self.checkpoint = str(path)
        self._policy = StartPolicy(self.model, bf16=bf16)

    @property
    def image_width(self) -> int:
        return int(self.model.config.image_width)

    @property
    def image_height(self) -> int:
        return int(self.model.config.image_height)

    def reset(self, destination: str, seed: int | None = None) -> None:
        self._policy.reset(destination, seed)

    def act(self, observation: dict[str, Any]) -> int:
        try:
            return self._policy.act(observation)
        except (RuntimeError, ValueError) as error:
            raise SignnavError(f"START agent: {error}") from None
