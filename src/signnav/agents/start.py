"""START as an agent: a trained checkpoint run step by step, its history kept between steps.

    agent = make_agent("start", checkpoint="checkpoints/start-small.safetensors")
    agent.reset("Radiology")
    action = agent.act(observation)

Each frame is encoded once; the last k states are kept (:meth:`signnav.models.StartModel.step`), so a step
costs one frame's encoding and one pass of the temporal transformer. The agent sees only what a robot would
(the destination's name and the observations; the hint is already the destination's row). It takes the
most likely action (greedy), as the paper's evaluation does. The environment must render at the model's
image size (``image_width``): ``signnav eval`` does so; a hint crop larger than the model's is scaled down
to it.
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

    def __init__(self, checkpoint: str | os.PathLike[str] | None = None, threads: int | None = None) -> None:
        import torch

        from signnav.models import START_ACTION, load_checkpoint

        path = Path(checkpoint) if checkpoint is not None else DEFAULT_CHECKPOINT
        if not path.is_file():
            raise SignnavError(f"{path}: no such START checkpoint (train one with signnav train)")
        if threads is not None:
            torch.set_num_threads(int(threads))
        self.model, self.extra = load_checkpoint(path)
        self.model.eval()
        self.checkpoint = str(path)
        self._start_action = START_ACTION
        self._previous = START_ACTION
        self._state: Any = None

    @property
    def image_width(self) -> int:
        return int(self.model.config.image_width)

    @property
    def image_height(self) -> int:
        return int(self.model.config.image_height)

    def reset(self, destination: str, seed: int | None = None) -> None:
        self._state = self.model.new_state(1)
        self._previous = self._start_action

    def act(self, observation: dict[str, Any]) -> int:
        import torch

        from signnav.models import batch_from_observations

        if self._state is None:
            raise SignnavError("StartAgent.act before reset")
        shape = tuple(observation["rgb"].shape[:2])
        if shape != (self.image_height, self.image_width):
            raise SignnavError(
                f"the observation is {shape[0]} x {shape[1]} but the model takes "
                f"{self.image_height} x {self.image_width}; render at its size (signnav eval --width)"
            )
        size = int(self.model.config.hint_size)
        if observation["hint"].shape[0] != size:  # a crop cut finer than the model reads: scale it down
            observation = {**observation, "hint": _resized(observation["hint"], size)}
        inputs = batch_from_observations(observation, self._previous)
        with torch.inference_mode():
            logits, self._state = self.model.step(self._state, inputs)
        action = int(logits[0].argmax())
        self._previous = action
        return action


def _resized(crop: Any, size: int) -> Any:
    import numpy as np
    from PIL import Image

    return np.asarray(Image.fromarray(np.asarray(crop)).resize((size, size), Image.BOX))
