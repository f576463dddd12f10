"""What an agent sees at each step, and what an agent is: shared by the envs, agents, models and the robot.

An observation is a dict of numpy arrays (the frames of the camera, the hint read from a sign):

=================  ====================  =========  ==========================================================
key                shape                 dtype      what
=================  ====================  =========  ==========================================================
``rgb``            (H, W, 3)             uint8      the colour image, rows top to bottom
``depth``          (H, W, 1)             float32    distance along the optical axis, metres, clipped to max
``hint``           (c, c, 3)             uint8      the crop of the arrow glyph the agent reads
                                                    (blank if none)
``hint_box``       (5,)                  float32    the paper's box feature: x_min, y_min, x_max, y_max (as
                                                    fractions of the image) and the box's share of the image
``hint_visible``   ()                    int64      1 when a hint is read, else 0 (box zeros, crop blank)
=================  ====================  =========  ==========================================================

A batch of observations has the same keys with a leading batch axis (:func:`stack`, :func:`unstack`).

An :class:`Agent` is told only the destination's name at the start of an episode, and sees only
observations: exactly what a robot in the building would have. The oracle, which also gets the episode and
the simulator's ``info``, is privileged and runs through a separate path (:mod:`signnav.runs.rollout`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

OBSERVATION_KEYS: tuple[str, ...] = ("rgb", "depth", "hint", "hint_box", "hint_visible")
DTYPES: dict[str, np.dtype] = {
    "rgb": np.dtype(np.uint8),
    "depth": np.dtype(np.float32),
    "hint": np.dtype(np.uint8),
    "hint_box": np.dtype(np.float32),
    "hint_visible": np.dtype(np.int64),
}
Observation = dict[str, Any]


@dataclass(frozen=True)
class ObservationSpec:
    """The shapes of one observation.

    Attributes:
        height, width: the camera image, pixels.
        hint_size: the hint crop's side, pixels.
        max_depth: depth is clipped to this, metres.
    """

    height: int = 128
    width: int = 128
    hint_size: int = 64
    max_depth: float = 10.0

    def __post_init__(self) -> None:
        for name in ("height", "width", "hint_size"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 4096:
                raise ValueError(f"ObservationSpec.{name} must be an integer in [1, 4096], got {value!r}")
        if not self.max_depth > 0:
            raise ValueError(f"ObservationSpec.max_depth must be > 0 m, got {self.max_depth}")

    @property
    def shapes(self) -> dict[str, tuple[int, ...]]:
        h, w, c = self.height, self.width, self.hint_size
        return {"rgb": (h, w, 3), "depth": (h, w, 1), "hint": (c, c, 3), "hint_box": (5,), "hint_visible": ()}

    def empty(self) -> Observation:
        """An observation of zeros (no hint), e.g. to warm up a policy."""
        return {key: np.zeros(shape, DTYPES[key]) for key, shape in self.shapes.items()}

    def check(self, observation: Observation) -> None:
        """ValueError naming the first key that is missing or has the wrong shape or dtype."""
        if not isinstance(observation, dict):
            raise ValueError(f"an observation is a dict of arrays, got {type(observation).__name__}")
        for key, shape in self.shapes.items():
            if key not in observation:
                raise ValueError(f"observation has no {key!r} (keys are {', '.join(OBSERVATION_KEYS)})")
            value = np.asarray(observation[key])
            if value.shape != shape or value.dtype != DTYPES[key]:
                raise ValueError(
                    f"observation[{key!r}] must be {DTYPES[key]} of shape {shape}, "
                    f"got {value.dtype} of shape {value.shape}"
                )


def stack(observations: Sequence[Observation]) -> Observation:
    """One batch from a list of observations: each key's arrays stacked on a new leading axis."""
    if not observations:
        raise ValueError("stack() needs at least one observation")
    return {
        key: np.stack([np.asarray(o[key], DTYPES[key]) for o in observations]) for key in OBSERVATION_KEYS
    }


def unstack(batch: Observation) -> list[Observation]:
    """The observations of a batch, in order (the inverse of :func:`stack`)."""
    count = len(batch["rgb"])
    return [{key: np.asarray(batch[key][i], DTYPES[key]) for key in OBSERVATION_KEYS} for i in range(count)]


def depth_thumbnail(depth: np.ndarray) -> np.ndarray:
    """Every fourth pixel of a depth image, (H, W) or (H, W, 1), as float32: what :func:`held_still`
    compares."""
    return np.asarray(depth, dtype=np.float32)[::4, ::4].copy()


def held_still(thumbnail: np.ndarray, last: np.ndarray | None) -> bool:
    """Whether the depth did not change from the last step's thumbnail to this one: after a forward step,
    something (a wall met head on, a corner, an obstacle beside the agent) held it where it stood."""
    return last is not None and bool(np.abs(thumbnail - last).max() < 1e-4)


@runtime_checkable
class Agent(Protocol):
    """What every (non-privileged) agent does. Actions: 0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT."""

    def reset(self, destination: str, seed: int | None = None) -> None:
        """Start an episode to the place called ``destination``; ``seed`` seeds any randomness of the agent
        for this episode (the same seed, the same actions)."""

    def act(self, observation: Observation) -> int:
        """The action for this observation."""
