"""START as an agent: a trained checkpoint run step by step, its history kept between steps.

    agent = make_agent("start")  # the shipped checkpoint; or checkpoint="runs/mine/best.safetensors"
    agent.reset("Radiology")
    action = agent.act(observation)

Each frame is encoded once; the last k states are kept (:meth:`signnav.models.StartModel.step`), so a step
costs one frame's encoding and one pass of the temporal transformer. The agent sees only what a robot would
(the destination's name and the observations; the hint is already the destination's row). It takes the
most likely action (greedy), as the paper's evaluation does. The environment must render at the model's
image size (``image_width``): ``signnav eval`` does so; a hint crop larger than the model's is scaled down
to it. ``bf16=True`` runs a copy of the model with bfloat16 weights (see :mod:`signnav.models.policy`).

Five behaviours of a robot around the model are on by default, as a deployed robot would have them
(``look_for_sign=False, unstick=False, explore=False, look_again=None, hand_over=None`` gives the bare
model, the paper's START); each chosen on val_seen episodes with the shipped checkpoint of its time
(benchmarks/README.md "The wall reflex", "When no sign is in view" and "When the model has not arrived"):

``look_for_sign=True`` does what a person does first in a building they do not know: at the start of an
episode the agent turns left in place until a hint is in view (at most a full turn), and only then hands the
episode to the model, with an empty history. The model learnt from the expert, which starts at a random
heading and turns at once towards the goal it knows; without a sign in view that first choice cannot be
learnt from what the camera sees, and an episode that starts the wrong way often ends far from the goal.
Turning in place adds steps but no path length, so SPL and DTW are not charged for it.

``unstick=True`` adds a wall reflex (:class:`~signnav.models.policy.WallReflex`): where a forward step did
not move the agent (the depth image stayed the same), it does not drive into that heading again from there,
and turns away, the way the model prefers, until a forward step moves it. The expert never drives into a
wall, so the model has not learnt to leave one; without the reflex most of its failed episodes end in a loop
at a wall (forward, a turn, forward, the turn back) until the step limit.

``explore=True`` runs the rule agent (:class:`~signnav.agents.rule.RuleAgent`) beside the model, fed every
frame and told every action taken, and lets it drive while no sign guides the model: from the start until
the first hint is in view (its first move is a look round, so it stands in for ``look_for_sign``), and, with
``look_again``, after a look round that showed none, until a hint is in view again. It heads for the open
way that leads farthest into places it has not been, and follows what signs it has read, kept in its own
odometry frame. A fifth of the lsi val_seen episodes (two fifths in the airports) start where no sign is in
view from the start in any direction; the model, which learnt from an expert that knows the way, guesses
there.

``look_again=N`` turns a full circle in place, looking for a sign, once N of the model's steps in a row have
had no hint in view (the model sees every frame of it, and its history counts the turns); the circle ends
as soon as a hint is in view. Default 60, with ``explore``: 0.815 on 400 val_seen episodes against 0.8125
at 40 (and higher NDTW, SDTW and SPL; 0.810 as the hand-over is now, against 0.772 with neither). Alone,
without ``explore``: 0.795 at 40, 0.785 at 60, and 0.700 at 20, where the circles broke the model's way
more often than they found a sign (0.772 without any).

``hand_over=N`` gives the rest of an episode to the rule agent once N steps have passed without a STOP
(whoever took them): it has seen every frame and been told every action, so its odometry and the signs it
has read are up to date; it looks round first where the model had the robot, then drives, and its STOP
ends the episode. The model is not run after the hand-over. An episode the model has not ended in N steps
is mostly one it is lost in and would end at the step limit; the rule agent, which searches the building
instead of guessing, finds the goal in some of them. Default 300 (of the 500-step limit), chosen on 400
val_seen episodes (0.805 at 150, 0.8175 at 250, 0.84 at 300, 0.83 at 350, 0.825 at 400, 0.810 without) and
confirmed on 1,600 (0.826 against 0.794: 87 episodes won, 37 lost, exact p 8e-6). It counts steps, not
metres, and holds on long episodes too: on the long-horizon preset's 40-200 m episodes (step limits up to
2,703) 300 gave SR 0.74 on val_seen, 600 0.74, 1,000 0.68 and none 0.54 (the rule agent alone 0.78): there
the model alone falls behind with every hundred metres, and the rule agent, handed the robot after the
first 40-60 m, does most of the way (benchmarks/README.md "Checking the model's STOP ... long horizons").

``stop_threshold=P`` stops only where the model gives STOP a probability of at least P; where STOP is the
most likely action but less sure than that, the agent takes the most likely other action. STOP ends an
episode, so one premature STOP among a hundred steps fails it. Off by default (greedy, as the paper
evaluates); on 200 val_seen episodes it did not help a DAgger checkpoint (SR 0.565 at 0.6 against 0.585):
the STOPs it removed were a lost policy's, and became step-limit endings (benchmarks/README.md "START").

``mirror=True`` runs the model on the frame and on its mirror image, each with its own history, and takes
the action of their mean (:class:`~signnav.models.policy.StartPolicy`). Off by default: on 400 val_seen
episodes with the stage-4 checkpoint it gave SR 0.7225 against 0.7375 (benchmarks/README.md "The frame and
its mirror image").

``rule_options={"field": value, ...}`` sets fields of the rule agent's config
(:class:`~signnav.agents.rule.RuleAgentConfig`) for the rule agent that explores and takes the hand-over
(default: its defaults).

``ensemble=["other.safetensors", ...]`` runs those checkpoints beside the main one, each with its own
history, and takes the action of the mean of all the models' log-probabilities (an ensemble; the models
must take the same image and hint sizes; not with ``mirror=True``). With an ensemble, ``stop_threshold`` is
read off the mean's softmax. Off by default: the shipped file with a weaker DAgger run's best beside it
scored between the two on 400 val_seen episodes (benchmarks/README.md "Mirror training from the shipped
file").
"""

from __future__ import annotations

import inspect
import math
import os
from pathlib import Path
from typing import Any

from signnav.errors import SignnavError
from signnav.geometry import TURN_ANGLE, Action

FULL_TURN = round(2 * math.pi / TURN_ANGLE)  # turns in place that make a full turn (24 of 15 degrees)

# The defaults until 2026-12-24 (session 30 added explore and look_again, session 32 hand_over): what a
# folder ran whose run key does not name a behaviour.
EARLIER_BEHAVIOURS = {
    "look_for_sign": True,
    "unstick": True,
    "explore": False,
    "look_again": None,
    "hand_over": None,
}

# The project's trained ``small`` START, shipped inside the package (see its README.md beside it).
DEFAULT_CHECKPOINT = Path(__file__).resolve().parents[1] / "checkpoints" / "start-small.safetensors"


class StartAgent:
    """A START policy from a checkpoint (default: the project's trained ``small`` one)."""

    privileged = False

    def __init__(
        self,
        checkpoint: str | os.PathLike[str] | None = None,
        threads: int | None = None,
        bf16: bool = False,
        look_for_sign: bool = True,
        stop_threshold: float | None = None,
        unstick: bool = True,
        mirror: bool = False,
        ensemble: list[str | os.PathLike[str]] | tuple[str | os.PathLike[str], ...] | None = None,
        look_again: int | None = 60,
        explore: bool = True,
        hand_over: int | None = 300,
        rule_options: dict[str, Any] | None = None,
    ) -> None:
        if ensemble is not None and (
            not isinstance(ensemble, (list, tuple))
            or not all(isinstance(p, (str, os.PathLike)) for p in ensemble)
        ):
            raise SignnavError(f"ensemble must be a list of checkpoint paths, got {ensemble!r}")
        for name, value in (
            ("look_for_sign", look_for_sign),
            ("unstick", unstick),
            ("mirror", mirror),
            ("explore", explore),
        ):
            if not isinstance(value, bool):
                raise SignnavError(f"{name} must be true or false, got {value!r}")
        if stop_threshold is not None and (
            isinstance(stop_threshold, bool)
            or not isinstance(stop_threshold, (int, float))
            or not 0.0 <= stop_threshold <= 1.0
        ):
            raise SignnavError(f"stop_threshold must be a probability in [0, 1], got {stop_threshold!r}")
        if look_again is not None and (
            isinstance(look_again, bool) or not isinstance(look_again, int) or look_again < 1
        ):
            raise SignnavError(f"look_again must be a whole number of steps >= 1, got {look_again!r}")
        if hand_over is not None and (
            isinstance(hand_over, bool) or not isinstance(hand_over, int) or hand_over < 1
        ):
            raise SignnavError(f"hand_over must be a whole number of steps >= 1, got {hand_over!r}")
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
        partners = []
        for other in ensemble or []:
            if not Path(other).is_file():
                raise SignnavError(f"{other}: no such START checkpoint (in ensemble)")
            partners.append(load_checkpoint(other)[0])
        try:
            self.policy = StartPolicy(
                self.model,
                bf16=bf16,
                stop_threshold=stop_threshold,
                unstick=unstick,
                mirror=mirror,
                partners=partners,
            )
        except ValueError as error:
            raise SignnavError(f"START agent: {error}") from None
        self.model = self.policy.model  # the network it runs: with bf16 the copy, the float32 one let go
        self.look_for_sign = look_for_sign
        self.unstick = unstick
        self._search_turns = 0  # turns left to make looking for a sign; 0 once the model has the episode
        self._searched = False  # the last action was a search turn, not the model's
        self.look_again = look_again
        self.explore = explore
        self.hand_over = hand_over
        self._explorer = None
        if rule_options is not None and not isinstance(rule_options, dict):
            raise SignnavError(f"rule_options must be a dict of RuleAgentConfig fields, got {rule_options!r}")
        if rule_options and not explore and hand_over is None:
            raise SignnavError("rule_options needs a rule agent beside the model (explore or hand_over)")
        if explore or hand_over is not None:
            from signnav.agents.rule import RuleAgent, RuleAgentConfig

            try:
                rule_config = RuleAgentConfig(**(rule_options or {}))
            except (TypeError, ValueError) as error:  # a field it does not have, or a bad value of one
                raise SignnavError(f"rule_options: {error}") from None
            self._explorer = RuleAgent(rule_config)
        self._exploring = False  # the rule agent drives: no hint has been in view yet this episode
        self._unseen = 0  # the model's steps since a hint was last in view
        self._again_turns = 0  # turns left to make looking again
        self._lost = False  # a look again showed no sign: the rule agent drives until one is in view
        self._steps = 0  # steps of this episode so far

    @property
    def image_width(self) -> int:
        return int(self.model.config.image_width)

    @property
    def image_height(self) -> int:
        return int(self.model.config.image_height)

    @property
    def rule_agent(self) -> Any:
        """The :class:`~signnav.agents.rule.RuleAgent` beside the model (it explores and takes the
        hand-over; its ``config`` and ``memory`` can be read), or None when neither ``explore`` nor
        ``hand_over`` asks for one."""
        return self._explorer

    @property
    def model_saw_frame(self) -> bool:
        """Whether the frame the last :meth:`act` was given went into the model's history: False while the
        agent looked for a sign or the rule agent explored before the first hint, and after the hand-over
        (DAgger collected by this agent records just those frames, :mod:`signnav.training.data`)."""
        return not self._searched

    @property
    def handed_over(self) -> bool:
        """Whether the last :meth:`act` gave the robot to the rule agent for the rest of the episode
        (``hand_over`` steps had passed before it)."""
        return self.hand_over is not None and self._steps > self.hand_over

    def reset(self, destination: str, seed: int | None = None) -> None:
        self.policy.reset(destination, seed)
        self._search_turns = FULL_TURN if self.look_for_sign and not self.explore else 0
        self._searched = False
        if self._explorer is not None:
            self._explorer.reset(destination, seed)
        self._exploring = self.explore
        self._unseen = 0
        self._again_turns = 0
        self._lost = False
        self._steps = 0

    def act(self, observation: dict[str, Any]) -> int:
        visible = bool(int(observation["hint_visible"]))
        explorer = self._explorer
        wanted = None
        steps, self._steps = self._steps, self._steps + 1
        if self.hand_over is not None and steps >= self.hand_over:  # the rule agent has the rest of it
            if steps == self.hand_over and self._model_drives():
                explorer.look_round()  # type: ignore[union-attr]  # its plans are stale: it looks round first
            self._searched = True
            return int(explorer.act(observation))  # type: ignore[union-attr]
        if self._feeding():
            # The rule agent sees every frame while it may drive again, so that its odometry and what it has
            # read keep up; a circle that starts now is its look round too, from this frame on.
            if self._circle_starts(visible):
                explorer.look_round()  # type: ignore[union-attr]
            wanted = explorer.act(observation)  # type: ignore[union-attr]
        action = self._act(observation, visible, wanted)
        if wanted is not None:
            explorer.executed(action)  # type: ignore[union-attr]  # what was done, whoever chose it
        return action

    def _feeding(self) -> bool:
        """Whether the rule agent sees this frame: while it drives, or may drive again later."""
        return self._explorer is not None and (
            self._exploring or self.look_again is not None or self.hand_over is not None
        )

    def _model_drives(self) -> bool:
        """Whether the model had the robot at the last step: the rule agent was neither driving nor looking
        round with a circle of ``look_again``."""
        return not self._exploring and not self._lost and self._again_turns == 0

    def _circle_starts(self, visible: bool) -> bool:
        """Whether this step, the model's, starts a circle of ``look_again``."""
        return (
            self.look_again is not None
            and not visible
            and not self._exploring
            and not self._lost
            and self._again_turns == 0
            and self._unseen + 1 >= self.look_again  # type: ignore[operator]
        )

    def _act(self, observation: dict[str, Any], visible: bool, wanted: int | None) -> int:
        if self._exploring:  # the model has not seen a frame yet: its history starts with the first hint
            if not visible:
                self._searched = True
                return int(wanted)  # type: ignore[arg-type]
            self._exploring = False
        if self._search_turns > 0:  # the model has not seen a frame yet: its history starts here
            if not visible:
                self._search_turns -= 1
                self._searched = True
                return int(Action.TURN_LEFT)
            self._search_turns = 0
        self._searched = False
        try:
            action = self.policy.act(observation)
        except (RuntimeError, ValueError) as error:
            raise SignnavError(f"START agent: {error}") from None
        if self.look_again is None:
            return action
        chosen = self._look_again(visible, action, wanted)
        if chosen != action:
            self.policy.executed(chosen)
        return chosen

    def _look_again(self, visible: bool, action: int, wanted: int | None) -> int:
        """The model's ``action``, or a turn left of a search for a sign: once ``look_again`` of the model's
        steps in a row have had no hint in view, the agent turns a full circle in place, until a hint comes
        into view. With ``explore``, a circle that shows none hands the robot to the rule agent (its action
        ``wanted``), which has looked round with it, until a hint is in view again."""
        if visible:
            self._unseen, self._again_turns, self._lost = 0, 0, False
            return action
        if self._lost:
            return int(wanted)  # type: ignore[arg-type]
        if self._again_turns == 0:
            self._unseen += 1
            if self._unseen < self.look_again:  # type: ignore[operator]
                return action
            self._unseen, self._again_turns = 0, FULL_TURN
        if action == int(Action.STOP):  # the model's own decision to end the episode stands
            return action
        self._again_turns -= 1
        self._lost = self._again_turns == 0 and self.explore
        return int(Action.TURN_LEFT)

    def executed(self, action: int) -> None:
        """Tell the agent that ``action``, not the one :meth:`act` returned, was carried out (a safety layer
        or an operator overrode it), so that the model's history, the wall reflex and (with ``explore``) the
        rule agent's odometry count the action taken. Before the model's first step (the search for a sign,
        or the rule agent's exploring) the model has no history yet: nothing to tell it."""
        try:
            Action(action)
            if self._feeding():
                self._explorer.executed(action)  # type: ignore[union-attr]
            if not self._searched:
                self.policy.executed(action)
        except (RuntimeError, ValueError) as error:
            raise SignnavError(f"START agent: {error}") from None


# The behaviours around the model and their defaults, read off the constructor. An evaluation's run key
# holds them resolved (signnav.evaluation.runfolder), so that a folder is resumed only by the same agent.
BEHAVIOURS = {
    name: inspect.signature(StartAgent).parameters[name].default
    for name in ("look_for_sign", "unstick", "explore", "look_again", "hand_over")
}
