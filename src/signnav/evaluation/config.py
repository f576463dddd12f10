"""``EvalConfig``: what ``signnav eval`` runs, validated once and saved beside its results."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

from signnav.episodes.format import SPLITS
from signnav.errors import SignnavError
from signnav.sim.hints import CROP_SOURCES, CropSource
from signnav.sim.noise import NOISE_NAMES, NoiseName
from signnav.sim.simulator import RENDERERS

Renderer = Literal["fast", "mesh"]
Split = Literal["train", "val_seen", "val_unseen"]


@dataclass(frozen=True)
class EvalConfig:
    """An evaluation of one agent over one split.

    Attributes:
        agent: a name of :data:`signnav.agents.AGENTS` (oracle, random, rule, ...).
        data: the dataset folder.
        split: "train", "val_seen" or "val_unseen".
        out: the folder of results (resumed when it holds this same evaluation).
        episodes: N episodes spread evenly over the split (None: all of them).
        offset: with ``episodes``, take each of the N that many episodes on
            (:func:`~signnav.episodes.format.spread_evenly`): offsets 0 to (split size // N) - 1 give
            disjoint sets of N, so a choice made on offset 0's episodes can be checked on fresh ones.
        checkpoint: weights for a learned agent.
        agent_options: keyword arguments of the agent's constructor (e.g. ``{"look_for_sign": True}`` for
            START); an option the agent does not take is an error when the agent is made.
        workers: local processes (or Ray CPUs with ``ray="local"``).
        ray: a Ray cluster's address, or "local" to start one here; None runs local processes.
        seed: the run's seed; each episode's seed comes from it and the episode.
        max_steps: the step limit of every episode; None: VLN-CE's 500, raised to three times the oracle's
            action count for an episode that needs more (:func:`signnav.sim.simulator.episode_step_limit`).
        width: the camera image's side, pixels (None: the agent's own, e.g. a learned model's input size, or
            128).
        renderer: "fast" or "mesh".
        noise: the simulated robot's noise profile, "clean", "realistic" or "harsh"
            (:data:`signnav.sim.noise.NOISE_PROFILES`).
        crop_from: where the hint crop is cut from: "sensor" (the 1280 px camera a real robot's detector
            reads) or "observation" (the agent's own RGB image); see :class:`signnav.sim.hints.HintConfig`.
        arrival_hint: give a place's arrival mark as the hint (signnav's addition to the paper's task).
        pictures: top-down pictures of this many episodes.
        progress: show a progress bar.
        overwrite: discard an earlier evaluation in ``out``, or write into a folder that is not one.
    """

    agent: str
    data: str
    split: Split
    out: str
    episodes: int | None = None
    offset: int = 0
    checkpoint: str | None = None
    agent_options: dict[str, Any] = field(default_factory=dict)
    workers: int = 1
    ray: str | None = None
    seed: int = 0
    max_steps: int | None = None
    width: int | None = None
    renderer: Renderer = "fast"
    noise: NoiseName = "clean"
    crop_from: CropSource = "sensor"
    arrival_hint: bool = True
    pictures: int = 8
    progress: bool = True
    overwrite: bool = False

    def __post_init__(self) -> None:
        from signnav.agents import AGENTS
        from signnav.datasets.build import check_seed

        if self.agent not in AGENTS:
            raise SignnavError(f"unknown agent {self.agent!r}; agents are {', '.join(sorted(AGENTS))}")
        if self.split not in SPLITS:
            raise SignnavError(f"unknown split {self.split!r}; splits are {', '.join(SPLITS)}")
        for name in ("data", "out"):
            object.__setattr__(self, name, str(Path(getattr(self, name))))
        if self.checkpoint is not None:
            object.__setattr__(self, "checkpoint", str(Path(self.checkpoint)))
        options = self.agent_options
        if not isinstance(options, dict) or not all(isinstance(k, str) for k in options):
            raise SignnavError(f"agent_options must map names to values, got {self.agent_options!r}")
        if "checkpoint" in self.agent_options:
            raise SignnavError("give the checkpoint as checkpoint, not as an agent option")
        _at_least("episodes", self.episodes, 1, optional=True)
        _at_least("offset", self.offset, 0)
        if self.offset and self.episodes is None:
            raise SignnavError("offset needs episodes (N of the split, each taken that many episodes on)")
        _at_least("workers", self.workers, 1)
        _at_least("max_steps", self.max_steps, 1, optional=True)
        _at_least("pictures", self.pictures, 0)
        check_seed(self.seed)
        if self.width is not None and (
            isinstance(self.width, bool) or not isinstance(self.width, int) or not 8 <= self.width <= 2048
        ):
            raise SignnavError(f"width must be an integer in [8, 2048] pixels, got {self.width!r}")
        if self.renderer not in RENDERERS:
            raise SignnavError(f"renderer must be one of {', '.join(RENDERERS)}, got {self.renderer!r}")
        if self.noise not in NOISE_NAMES:
            raise SignnavError(f"unknown noise profile {self.noise!r}; profiles are {', '.join(NOISE_NAMES)}")
        if self.crop_from not in CROP_SOURCES:
            raise SignnavError(f"crop_from must be one of {', '.join(CROP_SOURCES)}, got {self.crop_from!r}")
        if not isinstance(self.arrival_hint, bool):
            raise SignnavError(f"arrival_hint must be True or False, got {self.arrival_hint!r}")

    def run_key(self) -> dict[str, Any]:
        """What must match for a run to resume an earlier one in the same folder."""
        keep = (
            "agent",
            "data",
            "split",
            "checkpoint",
            "agent_options",
            "seed",
            "max_steps",
            "width",
            "renderer",
            "noise",
            "crop_from",
            "arrival_hint",
        )
        return {k: getattr(self, k) for k in keep}

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _at_least(name: str, value: Any, least: int, optional: bool = False) -> None:
    if value is None and optional:
        return
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise SignnavError(f"{name} must be an integer >= {least}, got {value!r}")


def same_folder(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether two paths name the same folder (after links)."""
    return Path(a).resolve() == Path(b).resolve()
