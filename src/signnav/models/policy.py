"""START run as a policy, one step at a time, its history kept between steps: for one robot
(:class:`StartPolicy`: ``reset(destination)`` / ``act(observation)``, the agent protocol) and for n agents
stepping together (:class:`BatchStartPolicy`: what DAgger's collection runs).

Each frame is encoded once and the last k states kept (:meth:`~signnav.models.StartModel.step`). Actions are
the most likely ones (greedy), as the paper evaluates. A hint crop larger than the model's is scaled down to
its size; the image must be the model's size. ``bf16=True`` runs a copy of the model with bfloat16 weights
(channels-last for its convolutions): on CPUs with AMX the ``paper`` preset steps in 40-64 ms on two
threads instead of 69-77 (``signnav bench policy``, 2026-12-15), at the cost of logits that differ in the
third digit, which can flip a near tie between two actions. (Autocast is not used: at one frame a step it
spends longer casting the weights than it saves.)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from signnav.geometry import TURN_ANGLE, Action
from signnav.models.inputs import OBSERVATION_KEYS, START_ACTION, batch_from_observations
from signnav.models.modeling_start import StartModel
from signnav.observation import depth_thumbnail, held_still


def fit_hint(observations: dict[str, Any], size: int) -> dict[str, Any]:
    """``observations`` (one or a batch) with the hint crop scaled down to ``size`` if it is larger."""
    hint = np.asarray(observations["hint"])
    if hint.shape[-2] == size:
        return observations
    from PIL import Image

    def scale(crop: np.ndarray) -> np.ndarray:
        return np.asarray(Image.fromarray(crop).resize((size, size), Image.BOX))

    scaled = scale(hint) if hint.ndim == 3 else np.stack([scale(c) for c in hint])
    return {**observations, "hint": scaled}


def check_image(observations: dict[str, Any], model: StartModel) -> None:
    shape = tuple(np.shape(observations["rgb"])[-3:-1])
    wanted = (model.config.image_height, model.config.image_width)
    if shape != wanted:
        raise ValueError(
            f"the observation is {shape[0]} x {shape[1]} but the model takes {wanted[0]} x {wanted[1]}; "
            "render at its size"
        )


def inference_model(model: StartModel, bf16: bool = False) -> StartModel:
    """``model`` in eval mode; with ``bf16``, a copy of it with bfloat16 weights, channels-last."""
    if not bf16:
        return model.eval()
    import copy

    fast = copy.deepcopy(model).eval().to(torch.bfloat16)
    return fast.to(memory_format=torch.channels_last)


def choose(logits: torch.Tensor, stop_threshold: float | None = None) -> torch.Tensor:
    """The most likely action of each row of ``logits`` (n, 4); with ``stop_threshold``, STOP only where its
    probability is at least that, the most likely other action where STOP is the most likely but less sure."""
    chosen = logits.argmax(dim=-1)
    if stop_threshold is None:
        return chosen
    from signnav.geometry import Action

    stop = int(Action.STOP)
    unsure = (chosen == stop) & (logits.float().softmax(dim=-1)[:, stop] < stop_threshold)
    if bool(unsure.any()):
        others = logits.clone()
        others[:, stop] = -torch.inf
        chosen = torch.where(unsure, others.argmax(dim=-1), chosen)
    return chosen


HEADINGS = round(2 * np.pi / TURN_ANGLE)  # headings a robot can face at one place (24 of 15 degrees)

# An action in the mirror image: left and right swapped (STOP, forward and the episode's start kept).
MIRRORED_ACTION = np.array([0, 1, 3, 2, START_ACTION], dtype=np.int64)


def mirrored(observation: dict[str, Any]) -> dict[str, Any]:
    """One observation as a camera would see the building's mirror image (left and right swapped): the
    images and the hint crop flipped about their vertical centre line, the hint's box with them. The camera's
    centre is the image's (:mod:`signnav.sim.camera`), so the flip is exact; the paper's signs carry arrows
    only, and a left arrow's mirror image is a right arrow, so a mirrored episode is one of a mirrored
    building. (Signs drawn with place names, ``labels=True``, read backwards in it.)"""
    box = np.asarray(observation["hint_box"], dtype=np.float32)
    flipped_box = box.copy()
    if float(np.asarray(observation["hint_visible"])):
        flipped_box[0], flipped_box[2] = 1.0 - box[2], 1.0 - box[0]
    return {
        **observation,
        "rgb": np.ascontiguousarray(np.asarray(observation["rgb"])[:, ::-1]),
        "depth": np.ascontiguousarray(np.asarray(observation["depth"])[:, ::-1]),
        "hint": np.ascontiguousarray(np.asarray(observation["hint"])[:, ::-1]),
        "hint_box": flipped_box,
    }


def mirror_mean(logits: torch.Tensor) -> torch.Tensor:
    """(2, 4) logits of one frame and of its mirror image -> (1, 4): the mean of the two log-probabilities,
    the mirror's left and right swapped back."""
    log_p = logits.float().log_softmax(dim=-1)
    swap = torch.as_tensor(MIRRORED_ACTION[:4])
    return ((log_p[0] + log_p[1, swap]) / 2)[None]


def ensemble_mean(logits: Sequence[torch.Tensor]) -> torch.Tensor:
    """(n, 4) logits of each of several models -> (n, 4): the mean of their log-probabilities."""
    return torch.stack([x.float().log_softmax(dim=-1) for x in logits]).mean(dim=0)


def _sizes(model: StartModel) -> tuple[int, int, int]:
    c = model.config
    return (int(c.image_height), int(c.image_width), int(c.hint_size))


class WallReflex:
    """What a robot's base does when it drives into something: it stops trying that heading, and turns away.

    It keeps, in the agent's own frame (turns counted), the headings at which a forward step has not moved
    the agent since the last one that did: a forward step *held* it where the depth image after it is the
    same as before (:func:`~signnav.observation.held_still`, as the rule agent detects it). When the policy
    asks for a forward step at a held heading, the reflex takes over: it turns the way the policy prefers (its
    TURN_LEFT or TURN_RIGHT logit, whichever is higher) until it faces a heading not yet held there, tries a
    forward step, and hands back to the policy once a step has moved the agent. The policy still sees every
    frame and the action taken. Without it the ``small`` START, which learnt from an expert that never drives
    into a wall, ends most of its failed episodes in a loop at one (forward into it, a turn, forward, the
    turn back).
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.heading = 0  # turns made, modulo HEADINGS
        self.held: set[int] = set()
        self.turning = 0  # +1 turning left, -1 right, while the reflex has the robot; 0: the policy has it
        self.last_depth: np.ndarray | None = None

    def observe(self, depth: np.ndarray, previous: int) -> None:
        """The depth image after action ``previous`` (the one taken, whoever chose it)."""
        coarse = depth_thumbnail(depth)
        if previous == int(Action.TURN_LEFT):
            self.heading = (self.heading + 1) % HEADINGS
        elif previous == int(Action.TURN_RIGHT):
            self.heading = (self.heading - 1) % HEADINGS
        elif previous == int(Action.MOVE_FORWARD) and self.last_depth is not None:
            if held_still(coarse, self.last_depth):
                self.held.add(self.heading)
            else:
                self.held.clear()
                self.turning = 0
        self.last_depth = coarse

    def act(self, wanted: int, logits: torch.Tensor) -> int:
        """The action to take where the policy wants ``wanted`` (its logits (4,) beside)."""
        forward, left, right = int(Action.MOVE_FORWARD), int(Action.TURN_LEFT), int(Action.TURN_RIGHT)
        if len(self.held) >= HEADINGS:  # held every way round (boxed in): the policy has the robot back
            self.held.clear()
            self.turning = 0
        if not self.turning and wanted == forward and self.heading in self.held:
            self.turning = 1 if float(logits[left]) >= float(logits[right]) else -1
        if not self.turning:
            return wanted
        return forward if self.heading not in self.held else (left if self.turning > 0 else right)


class StartPolicy:
    """One robot's START policy (the agent protocol of :mod:`signnav.observation`); ``stop_threshold``: see
    :func:`choose`; ``unstick=True`` adds a :class:`WallReflex`.

    ``mirror=True`` runs the model twice a step, on the frame and on its mirror image (:func:`mirrored`),
    each with a history of its own (the mirrored one with left and right swapped in its past actions), and
    takes the action of the two runs' mean log-probabilities (:func:`mirror_mean`): a building and its mirror
    image are equally likely, so a policy should turn left in one where it turns right in the other, and the
    mean cancels the part of its choice that does not. The two frames are one batch of two.

    ``partners`` (other START models of the same image and hint sizes) make an ensemble: each runs on the
    frame with a history of its own (the same actions taken), and the action is that of the mean of all the
    models' log-probabilities (:func:`ensemble_mean`)."""

    def __init__(
        self,
        model: StartModel,
        bf16: bool = False,
        stop_threshold: float | None = None,
        unstick: bool = False,
        mirror: bool = False,
        partners: Sequence[StartModel] = (),
    ) -> None:
        if partners and mirror:
            raise ValueError("an ensemble (partners) and mirror=True cannot be combined")
        self.model = inference_model(model, bf16)
        sizes = _sizes(model)
        for partner in partners:
            if _sizes(partner) != sizes:
                raise ValueError(
                    f"a partner model takes images, hints of {_sizes(partner)} and this one {sizes}; "
                    "an ensemble's models must see the same frames"
                )
        self.partners = [inference_model(partner, bf16) for partner in partners]
        self.stop_threshold = stop_threshold
        self.reflex = WallReflex() if unstick else None
        self.mirror = mirror
        self._state = None
        self._partner_states: list = []
        self._previous = START_ACTION

    def reset(self, destination: str, seed: int | None = None) -> None:
        self._state = self.model.new_state(2 if self.mirror else 1)
        self._partner_states = [partner.new_state(1) for partner in self.partners]
        self._previous = START_ACTION
        if self.reflex is not None:
            self.reflex.reset()

    def act(self, observation: dict[str, Any]) -> int:
        if self._state is None:
            raise RuntimeError("act() before reset()")
        check_image(observation, self.model)
        observation = fit_hint(observation, self.model.config.hint_size)
        if self.mirror:
            both = [observation, mirrored(observation)]
            frames = {k: np.stack([np.asarray(o[k]) for o in both]) for k in OBSERVATION_KEYS}
            previous = np.array([self._previous, MIRRORED_ACTION[self._previous]])
            inputs = batch_from_observations(frames, previous)
        else:
            inputs = batch_from_observations(observation, self._previous)
        with torch.inference_mode():
            logits, self._state = self.model.step(self._state, inputs)
            if self.partners:
                every = [logits]
                for i, partner in enumerate(self.partners):
                    more, self._partner_states[i] = partner.step(self._partner_states[i], inputs)
                    every.append(more)
                logits = ensemble_mean(every)
        if self.mirror:
            logits = mirror_mean(logits)
        action = int(choose(logits, self.stop_threshold)[0])
        if self.reflex is not None:
            self.reflex.observe(observation["depth"], self._previous)
            action = self.reflex.act(action, logits[0])
        self._previous = action
        return action

    def executed(self, action: int) -> None:
        """Tell the policy that ``action``, not the one :meth:`act` returned, was carried out (a safety layer
        or a person overrode it): the model's next state and the reflex count the action taken."""
        if self._state is None:
            raise RuntimeError("executed() before reset()")
        self._previous = int(Action(action))


class BatchStartPolicy:
    """n agents' START policy, stepped together: ``reset(n)`` then ``act(batch, previous_actions)``;
    ``unstick=True`` gives each agent a :class:`WallReflex` (fed the actions taken, whoever chose them)."""

    def __init__(self, model: StartModel, bf16: bool = False, unstick: bool = False) -> None:
        self.model = inference_model(model, bf16)
        self.unstick = unstick
        self._state = None
        self._reflexes: list[WallReflex] = []

    def reset(self, n_envs: int) -> None:
        self._state = self.model.new_state(n_envs)
        self._reflexes = [WallReflex() for _ in range(n_envs)] if self.unstick else []

    def act(self, observations: dict[str, Any], previous_actions: np.ndarray) -> np.ndarray:
        if self._state is None:
            raise RuntimeError("act() before reset()")
        check_image(observations, self.model)
        observations = fit_hint(observations, self.model.config.hint_size)
        inputs = batch_from_observations(observations, np.asarray(previous_actions, dtype=np.int64))
        with torch.inference_mode():
            logits, self._state = self.model.step(self._state, inputs)
        actions = logits.argmax(dim=-1).numpy().astype(np.int64)
        for i, reflex in enumerate(self._reflexes):
            reflex.observe(observations["depth"][i], int(previous_actions[i]))
            actions[i] = reflex.act(int(actions[i]), logits[i])
        return actions
