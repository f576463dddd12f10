"""Who drove the START agent, step by step, and which signs of being lost come before a failure.

Usage: .venv/bin/python benchmarks/start_timelines.py --eval runs/eval/seen400-o1/val_seen/default \
           [--rule runs/eval/seen400-o1/val_seen/rule] [--workers 2] [--out timelines.jsonl]

The START agent is a model with the rule agent beside it (``explore``, ``look_again``, ``hand_over``): at
each step one of them drives. This replays a START ``signnav eval`` folder's episodes with its config (as
``stops_beside_rule.py`` does; the replay must give the folder's outcome in every episode) and records, at
every step, who chose the action (``model``; ``explore``: the rule agent before the first hint; ``search``:
``look_for_sign``'s turns, without ``explore``; ``circle``: a look-again circle; ``lost``: the rule agent
after a circle that showed no sign; ``hand_over``), whether a hint was in view, the model's confidence where
it chose (its highest softmax probability on the frame, before the wall reflex or a mirror or ensemble
partner has a say), and the geodesic distance to the goal after the step. ``--out`` keeps those timelines
(one JSON line an episode).

It prints one JSON line: the replayed SR, and for a few signals the agent could see (a look-again circle
that found no sign, a second circle, the model unsure over its last 20 steps), how many of the episodes
still running when the signal first fires before the hand-over step went on to succeed or to fail, and,
with ``--rule`` (the rule agent's folder of the same episodes), how many of the failures the rule agent
alone reached: an earlier hand-over on that signal can win at most those and risks the successes. About 5
minutes for 400 val_seen episodes on 2 workers.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from signnav.errors import SignnavError
from signnav.evaluation import EvalConfig
from signnav.evaluation.evaluate import evaluation_env, make_evaluated_agent
from signnav.evaluation.replay import replay_episodes, start_folder_beside_rule
from signnav.evaluation.runfolder import read_records
from signnav.fileio import atomic_write_bytes
from signnav.geometry import Action
from signnav.runs.rollout import run_episode

STOP = int(Action.STOP)

UNSURE_WINDOW = 20  # the model's last steps whose mean probability of its choice is the "unsure" signal
UNSURE_BELOW = (0.45, 0.5)


def _who(agent: Any, step: int) -> str:
    """Who chooses the action at ``step``, read off the agent's state just before it acts."""
    if agent.hand_over is not None and step >= agent.hand_over:
        return "hand_over"
    if agent._exploring:  # noqa: SLF001
        return "explore"
    if agent._lost:  # noqa: SLF001
        return "lost"
    if agent._again_turns > 0:  # noqa: SLF001
        return "circle"
    if agent._search_turns > 0:  # noqa: SLF001  # look_for_sign without explore
        return "search"
    return "model"


def _replay(job: tuple[EvalConfig, list[int]]) -> list[dict[str, Any]]:
    """Run the folder's agent over ``ids``; one timeline per episode."""
    import torch

    torch.set_num_threads(1)
    config, ids = job
    agent = make_evaluated_agent(config)
    env = evaluation_env(config)
    model = agent.policy.model
    step_model, act = model.step, agent.act
    steps: list[dict[str, Any]] = []
    chosen: list[float] = []  # the model's highest probability on the frame, when it ran this step

    def stepped(state, inputs):
        logits, state = step_model(state, inputs)
        chosen.append(float(logits[0].float().softmax(dim=-1).max()))  # row 0: the frame, not its mirror
        return logits, state

    def watched(observation: dict[str, Any]) -> int:
        who = _who(agent, agent._steps)  # noqa: SLF001
        chosen.clear()
        action = act(observation)
        hint = bool(int(observation["hint_visible"]))
        # A hint in view gives the model the robot back; and its own STOP stands during a circle.
        if (who in ("explore", "lost", "circle", "search") and hint) or (who == "circle" and action == STOP):
            who = "model"
        elif who == "model" and agent._again_turns > 0 and action != STOP:  # noqa: SLF001  # a circle began
            who = "circle"
        steps.append(
            {
                "who": who,
                "hint": hint,
                "p": round(chosen[-1], 4) if chosen and who == "model" else None,
                "action": int(action),
            }
        )
        return action

    model.step = stepped
    agent.act = watched
    rows = []
    distances: list[float] = []  # the geodesic distance to the goal after each step (the start first)

    def measured(_observation: dict[str, Any], info: dict[str, Any]) -> None:
        distances.append(round(float(info["distance_to_goal"]), 3))

    for episode_id in ids:
        steps.clear()
        distances.clear()
        rollout = run_episode(env, agent, episode_id, on_step=measured, seed=config.seed)
        for i, row in enumerate(steps):
            row["d"] = distances[i + 1]
        rows.append(
            {
                "episode_id": int(episode_id),
                "success": bool(rollout.success),
                "end": rollout.end,
                "steps": steps.copy(),
            }
        )
    return rows


def first_signals(steps: list[dict[str, Any]], limit: int) -> dict[str, int | None]:
    """The step at which each signal first fires, before ``limit`` (None: it did not)."""
    fired: dict[str, int | None] = {"lost": None, "second_circle": None}
    fired.update({f"unsure<{u:g}": None for u in UNSURE_BELOW})
    circles, recent = 0, []
    for i, row in enumerate(steps[:limit]):
        who = row["who"]
        if who == "lost" and fired["lost"] is None:
            fired["lost"] = i
        if who == "circle" and (i == 0 or steps[i - 1]["who"] != "circle"):
            circles += 1
            if circles == 2 and fired["second_circle"] is None:
                fired["second_circle"] = i
        if row["p"] is not None:
            recent = (recent + [row["p"]])[-UNSURE_WINDOW:]
            mean = sum(recent) / len(recent)
            for u in UNSURE_BELOW:
                key = f"unsure<{u:g}"
                if len(recent) == UNSURE_WINDOW and mean < u and fired[key] is None:
                    fired[key] = i
    return fired


def summarise(rows: list[dict[str, Any]], limit: int, rule: dict[int, bool] | None) -> dict[str, Any]:
    """For each signal: the episodes it fires in (before ``limit`` and before they end), by outcome, and
    (with ``rule``, the rule agent's success by episode) the failures among them the rule agent reached."""
    out: dict[str, Any] = {}
    for row in rows:
        for name, step in first_signals(row["steps"], limit).items():
            entry = out.setdefault(
                name, {"fired": 0, "then_success": 0, "then_failure": 0, "failure_rule_reached": 0}
            )
            if step is None:
                continue
            entry["fired"] += 1
            entry["then_success" if row["success"] else "then_failure"] += 1
            if not row["success"] and rule is not None and rule.get(row["episode_id"]):
                entry["failure_rule_reached"] += 1
    who: dict[str, int] = {}
    for row in rows:
        for step in row["steps"]:
            who[step["who"]] = who.get(step["who"], 0) + 1
    return {"signals": out, "steps_by_who": dict(sorted(who.items()))}


def tabulate(args: argparse.Namespace) -> dict[str, Any]:
    folder = Path(args.eval)
    records, config, agent = start_folder_beside_rule(folder, args.workers)
    rule = None
    if args.rule is not None:
        rule = {int(r["episode_id"]): bool(r["success"]) for r in read_records(args.rule)}
        missing = set(records) - set(rule)
        if missing:
            raise SignnavError(f"{args.rule}: lacks {len(missing)} of the episodes of {folder}")
    rows = replay_episodes(_replay, config, sorted(records), args.workers)
    same = sum(row["success"] == bool(records[row["episode_id"]]["success"]) for row in rows)
    limit = agent.hand_over if agent.hand_over is not None else max(len(r["steps"]) for r in rows)
    if args.out is not None:
        text = "".join(json.dumps(row, separators=(",", ":")) + "\n" for row in rows)
        atomic_write_bytes(Path(args.out), text.encode())
    return {
        "folder": str(folder),
        "episodes": len(rows),
        "replayed_sr": round(sum(r["success"] for r in rows) / len(rows), 4),
        "folder_sr": round(sum(bool(r["success"]) for r in records.values()) / len(records), 4),
        "replayed_as_recorded": same,
        "signals_before_step": limit,
        **summarise(rows, limit, rule),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--eval", required=True, help="a START signnav eval folder")
    parser.add_argument("--rule", default=None, help="the rule agent's eval folder of the same episodes")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=None, help="write every episode's timeline here (JSON lines)")
    args = parser.parse_args()
    try:
        print(json.dumps(tabulate(args)))
    except SignnavError as error:
        print(f"error: {error}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
