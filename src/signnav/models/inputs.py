"""The model's input batch, and the one conversion from the env's numpy observations to it.

    batch = batch_from_observations(episodes, actions)        # B episodes of T_i steps -> (B, T) tensors
    batch = batch_from_observations(obs, prev_action)          # one step of one agent -> (1, 1)
    batch = batch_from_observations(vector_obs, prev_actions)  # one step of the vector env's n agents
                                                               # -> (n, 1)

Episodes shorter than the longest are padded at their end; ``mask`` marks the real steps.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np
import torch
from torch import Tensor

NUM_ACTIONS = 4
START_ACTION = NUM_ACTIONS  # the "previous action" of an episode's first step
OBSERVATION_KEYS = ("rgb", "depth", "hint", "hint_box", "hint_visible")


@dataclass(frozen=True)
class StartInputs:
    """A batch of B episode sequences of T steps, as the model reads it.

    Attributes:
        rgb: (B, T, 3, H, W) uint8, or float in [0, 1].
        depth: (B, T, 1, H, W) float, metres along the optical axis.
        hint: (B, T, 3, c, c) uint8, or float in [0, 1]: the arrow crop (blank when none is visible).
        hint_box: (B, T, 5) float: normalised x_min, y_min, x_max, y_max and area; zeros without a hint.
        hint_visible: (B, T) bool.
        prev_action: (B, T) int64: the action taken before each step, START_ACTION (4) at an episode's start.
        mask: (B, T) bool: True on real steps, False on the padding after an episode's end.
    """

    rgb: Tensor
    depth: Tensor
    hint: Tensor
    hint_box: Tensor
    hint_visible: Tensor
    prev_action: Tensor
    mask: Tensor

    @property
    def shape(self) -> tuple[int, int]:
        """(B, T)."""
        return tuple(self.mask.shape)

    def to(self, device: torch.device | str) -> StartInputs:
        return StartInputs(**{f.name: getattr(self, f.name).to(device) for f in fields(self)})

    def step(self, t: int) -> StartInputs:
        """Step t of every sequence, as a (B, 1) batch."""
        return StartInputs(**{f.name: getattr(self, f.name)[:, t : t + 1] for f in fields(self)})


def previous_actions(actions: Tensor) -> Tensor:
    """(B, T) actions taken at each step -> (B, T) the action before each step, START_ACTION first."""
    start = torch.full_like(actions[:, :1], START_ACTION)
    return torch.cat([start, actions[:, :-1]], dim=1)


def batch_from_observations(
    observations: Sequence[Sequence[Mapping[str, np.ndarray]]] | Mapping[str, np.ndarray],
    actions: Sequence[Sequence[int]] | Sequence[int] | np.ndarray | int,
    device: torch.device | str | None = None,
) -> StartInputs:
    """Env observations -> a StartInputs batch.

    Args:
        observations: either B episodes, each a sequence of T_i observation dicts (``rgb`` (H, W, 3) uint8,
            ``depth`` (H, W, 1) float32, ``hint`` (c, c, 3) uint8, ``hint_box`` (5,), ``hint_visible`` 0/1);
            or one step: one observation dict, or B agents' as the vector env gives them (a dict of arrays
            with a leading B).
        actions: for episodes, B sequences of the actions taken at their steps (T_i, or T_i - 1 as the last is
            never anyone's previous action); for one step, the action(s) taken before it (START_ACTION at an
            episode's first step).
        device: where the tensors go.
    """
    if isinstance(observations, Mapping):
        single = np.ndim(observations["rgb"]) == 3
        arrays = {
            k: np.asarray(observations[k])[None] if single else np.asarray(observations[k])
            for k in OBSERVATION_KEYS
        }
        prev = torch.as_tensor(np.asarray(actions, dtype=np.int64)).view(-1, 1)
        if len(prev) != len(arrays["rgb"]):
            raise ValueError(f"{len(arrays['rgb'])} observations but {len(prev)} previous actions")
        episodes = [[{k: v[i] for k, v in arrays.items()}] for i in range(len(prev))]
        return _collate(episodes, prev, device)
    if len(observations) != len(actions):
        raise ValueError(f"{len(observations)} episodes of observations but {len(actions)} of actions")
    length = max(len(e) for e in observations)
    prev = torch.full((len(observations), length), START_ACTION, dtype=torch.int64)
    for i, (episode, taken) in enumerate(zip(observations, actions, strict=True)):
        if len(taken) < len(episode) - 1:
            raise ValueError(f"episode {i} has {len(episode)} observations but {len(taken)} actions")
        prev[i, 1 : len(episode)] = torch.as_tensor(np.asarray(taken[: len(episode) - 1], dtype=np.int64))
    return _collate(observations, prev, device)


def _collate(
    episodes: Sequence[Sequence[Mapping[str, np.ndarray]]], prev: Tensor, device: torch.device | str | None
) -> StartInputs:
    batch, length = prev.shape
    first = episodes[0][0]
    arrays = {
        k: np.zeros((batch, length, *np.shape(first[k])), np.asarray(first[k]).dtype)
        for k in OBSERVATION_KEYS
    }
    mask = np.zeros((batch, length), bool)
    for i, episode in enumerate(episodes):
        mask[i, : len(episode)] = True
        for t, observation in enumerate(episode):
            for key in OBSERVATION_KEYS:
                arrays[key][i, t] = observation[key]
    bad = (prev < 0) | (prev > START_ACTION)
    if bool(bad.any()):
        raise ValueError(f"actions must be in 0..{START_ACTION}, got {prev[bad][0].item()}")
    channels_first = (0, 1, 4, 2, 3)  # (B, T, H, W, C) -> (B, T, C, H, W)
    inputs = StartInputs(
        rgb=torch.from_numpy(arrays["rgb"]).permute(channels_first),
        depth=torch.from_numpy(arrays["depth"].astype(np.float32, copy=False)).permute(channels_first),
        hint=torch.from_numpy(arrays["hint"]).permute(channels_first),
        hint_box=torch.from_numpy(arrays["hint_box"].astype(np.float32, copy=False)),
        hint_visible=torch.from_numpy(arrays["hint_visible"].astype(bool)),
        prev_action=prev,
        mask=torch.from_numpy(mask),
    )
    return inputs if device is None else inputs.to(device)
