"""``EnvConfig``: everything an environment over a dataset needs, validated once, shared by both envs."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

from signnav.episodes.format import SPLITS
from signnav.errors import SignnavError
from signnav.sim.camera import CameraConfig
from signnav.sim.hints import HintConfig
from signnav.sim.noise import with_noise
from signnav.sim.simulator import SimConfig

Split = Literal["train", "val_seen", "val_unseen"]
EpisodeOrder = Literal["sequential", "random"]
EPISODE_ORDERS: tuple[str, ...] = get_args(EpisodeOrder)
_PROFILE_KNOBS = {"miss_rate", "box_jitter", "wrong_row_rate"}  # HintConfig fields a noise profile sets


@dataclass(frozen=True)
class EnvConfig:
    """An environment over one split of a dataset.

    Attributes:
        data: the dataset folder (made by ``signnav dataset build``).
        split: "train", "val_seen" or "val_unseen".
        episode_order: "sequential" (the split's order, round and round) or "random" (seeded by reset).
        max_scenes: scenes kept in memory at once (each load takes a second or so).
        sim: the simulated robot: camera, motion, hints, renderer, step limit, noise
            (:func:`sim_config` makes one from the common knobs and a noise profile's name).
    """

    data: str
    split: Split = "val_unseen"
    episode_order: EpisodeOrder = "sequential"
    max_scenes: int = 4
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        if not isinstance(self.data, (str, os.PathLike)):
            raise SignnavError(f"EnvConfig.data must be a dataset folder, got {self.data!r}")
        object.__setattr__(self, "data", str(Path(self.data)))
        if self.split not in SPLITS:
            raise SignnavError(f"unknown split {self.split!r}; splits are {', '.join(SPLITS)}")
        if self.episode_order not in EPISODE_ORDERS:
            raise SignnavError(
                f"EnvConfig.episode_order must be one of {EPISODE_ORDERS}, got {self.episode_order!r}"
            )
        if isinstance(self.max_scenes, bool) or not isinstance(self.max_scenes, int) or self.max_scenes < 1:
            raise SignnavError(f"EnvConfig.max_scenes must be an integer >= 1, got {self.max_scenes!r}")
        if not isinstance(self.sim, SimConfig):
            raise SignnavError(f"EnvConfig.sim must be a SimConfig, got {type(self.sim).__name__}")

    @classmethod
    def from_kwargs(
        cls,
        data: str | os.PathLike[str],
        split: str = "val_unseen",
        episode_order: str = "sequential",
        max_scenes: int = 4,
        sim: SimConfig | None = None,
        **knobs: Any,
    ) -> EnvConfig:
        """The config from ``gymnasium.make``-style keywords: a whole ``sim``, or its common knobs
        (:func:`sim_config`'s keywords). SignnavError naming a bad value."""
        if sim is not None and knobs:
            raise SignnavError(f"give either sim or its knobs ({', '.join(sorted(knobs))}), not both")
        return cls(data, split, episode_order, max_scenes, sim if sim is not None else sim_config(**knobs))  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def sim_config(
    width: int = 128,
    height: int | None = None,
    hfov_deg: float = 90.0,
    max_depth: float = 10.0,
    renderer: str = "fast",
    max_steps: int | None = None,
    noise: str | None = None,
    **hints: Any,
) -> SimConfig:
    """A SimConfig from the common knobs (the camera, the renderer, the step limit, a noise profile and any
    ``HintConfig`` field); SignnavError naming a bad value or an unknown keyword. ``max_steps`` None gives
    each episode its own limit (500, or three times the oracle's action count where that is more); a number is
    the limit of every episode. ``noise`` names a profile of :data:`signnav.sim.noise.NOISE_PROFILES`
    ("clean", "realistic", "harsh"), which sets the hint, actuation and depth noise together; None leaves them
    to the ``HintConfig`` keywords (no noise by default)."""
    if noise is not None and set(hints) & _PROFILE_KNOBS:
        given = ", ".join(sorted(set(hints) & _PROFILE_KNOBS))
        raise SignnavError(f"give either noise={noise!r} or its numbers ({given}), not both")
    try:
        camera = CameraConfig(width=width, height=height or width, hfov_deg=hfov_deg, max_depth=max_depth)
        limits = {} if max_steps is None else {"max_steps": max_steps, "step_limit_factor": 0.0}
        config = SimConfig(camera=camera, hints=HintConfig(**hints), renderer=renderer, **limits)
        return config if noise is None else with_noise(config, noise)
    except TypeError as error:
        raise SignnavError(f"unknown environment option: {error}") from None
    except ValueError as error:
        raise SignnavError(str(error)) from None
