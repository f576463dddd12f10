"""How right the rule agent's arrow reads are, by their template score, and what it does with a sharper
sensor, as JSON.

Usage: python benchmarks/rule_reads.py --data runs/lsi --split val_seen --episodes 400 --workers 2
       python benchmarks/rule_reads.py --data runs/lsi --split val_seen --kind airport --every 5 \\
           --sensor min_sensor_pixels=15

Runs the rule agent (its defaults, or ``--agent-set NAME=VALUE``) through episodes of a split: N spread
evenly over it (``--episodes``), or every ``--every``-th episode of the buildings of one ``--kind``. At
every frame with a hint it reads the crop as the agent does (:func:`signnav.agents.rule.arrows.read_arrow`)
and compares the read with the truth the simulator knows (the face and row the hint is of: the row's arrow,
or "arrival" for an arrival mark). Prints the reads per score bin with the share read right, the commonest
confusions among reads the agent trusts (score at least its ``min_read_score``; the agent also drops the
read of a glyph the image border cuts, which is counted here as any other), and the episodes' SR,
NDTW and step-limit endings per kind of building. ``--sensor NAME=VALUE`` sets a ``HintConfig`` field of the
simulated sensor (``min_sensor_pixels``, ``reading_distance``, ``sensor_width_px``, ...): what the agent would
do with a camera that reads signs from farther away. The truth is used only to score the reads, never by
the agent, except with ``--true-reads``, an ablation in which the agent's reader is replaced by the truth
(score 1): what the agent would do if it never misread a sign it is shown (the reads printed are still its
reader's). The agent still drops an arrow whose glyph the image border cuts and one on a face seen more than
``max_reading_angle_deg`` off its normal, as it does with its own reads. Seeded as ``signnav eval`` is
(``--seed``), so the same arguments give the same figures.
"""

from __future__ import annotations

import argparse
import collections
import json
from dataclasses import fields
from typing import Any

import numpy as np

import signnav.agents.rule.agent as rule_module
from signnav.agents import make_agent
from signnav.agents.rule.arrows import read_arrow
from signnav.cli.learning import parse_assignments
from signnav.datasets.build import check_seed
from signnav.env.config import EnvConfig, sim_config
from signnav.env.data import Dataset
from signnav.env.signnav_env import SignNavEnv
from signnav.episodes.format import spread_evenly
from signnav.errors import SignnavError
from signnav.evaluation.records import episode_record
from signnav.runs.parallel import map_chunks, scene_chunks
from signnav.runs.rollout import run_episode
from signnav.sim.hints import HintConfig

BINS = (0.0, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0001)


def run_episodes(job: tuple[dict[str, Any], list[int]]) -> list[dict[str, Any]]:
    """The reads and the outcome of each episode of ``job``'s ids."""
    setup, ids = job
    env = SignNavEnv(EnvConfig(setup["data"], setup["split"], sim=sim_config(width=128, **setup["sensor"])))
    agent = make_agent("rule", **setup["agent"])
    truth_now: list[str | None] = [None]  # the truth of the frame the agent is about to read
    reader = rule_module.read_arrow
    if setup["true_reads"]:  # an ablation: the agent reads every hint right, sure of it
        rule_module.read_arrow = lambda _crop, _margin=0.1: (truth_now[0], 1.0)  # type: ignore[assignment]
    try:
        return [_episode(env, agent, episode_id, setup["seed"], truth_now) for episode_id in ids]
    finally:
        rule_module.read_arrow = reader


def _episode(
    env: SignNavEnv, agent: Any, episode_id: int, seed: int, truth_now: list[str | None]
) -> dict[str, Any]:
    """One episode's reads (the agent's reader's, with the truth) and its outcome."""
    reads: list[tuple[str | None, float, str]] = []

    def look(observation: dict[str, Any], _info: dict[str, Any]) -> None:
        truth_now[0] = None
        if not int(observation["hint_visible"]):
            return
        hint = env.sim.frame()[2]
        face = env.sim.assets.scene.sign_faces[hint.face]
        truth = "arrival" if face.decision_point is None else face.rows[hint.row].arrow
        truth_now[0] = truth
        arrow, score = read_arrow(observation["hint"], agent.config.crop_margin)
        reads.append((arrow, float(score), truth))

    rollout = run_episode(env, agent, episode_id, on_step=look, seed=seed)
    record = episode_record(env.episode, rollout, 0.0)  # scored as signnav eval scores it
    return {
        **{key: record[key] for key in ("episode_id", "scene_id", "success", "ndtw", "end")},
        "reads": reads,
    }


def summarise(results: list[dict[str, Any]], kinds: dict[str, str], min_score: float) -> dict[str, Any]:
    reads = [r for result in results for r in result["reads"]]
    bins = []
    for low, high in zip(BINS[:-1], BINS[1:], strict=True):
        inside = [r for r in reads if low <= r[1] < high]
        right = sum(arrow == truth for arrow, _, truth in inside)
        bins.append(
            {
                "score": f"{low:.1f}-{min(high, 1.0):.1f}",
                "reads": len(inside),
                "right": round(right / len(inside), 3) if inside else None,
            }
        )
    wrong = collections.Counter(
        f"{truth} read as {arrow}" for arrow, score, truth in reads if score >= min_score and arrow != truth
    )
    episodes: dict[str, dict[str, Any]] = {}
    for kind in sorted({kinds.get(r["scene_id"], "?") for r in results}) + ["all"]:
        mine = [r for r in results if kind == "all" or kinds.get(r["scene_id"], "?") == kind]
        episodes[kind] = {
            "episodes": len(mine),
            "sr": round(float(np.mean([r["success"] for r in mine])), 4),
            "ndtw": round(float(np.mean([r["ndtw"] for r in mine])), 4),
            "at_step_limit": sum(r["end"] != "stop" for r in mine),
        }
    trusted = [r for r in reads if r[1] >= min_score]
    return {
        "frames_with_a_hint": len(reads),
        "trusted_reads": len(trusted),
        "trusted_right": round(sum(a == t for a, _, t in trusted) / len(trusted), 4) if trusted else None,
        "by_score": bins,
        "commonest_wrong_trusted": wrong.most_common(10),
        "episodes": episodes,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="runs/lsi")
    parser.add_argument("--split", default="val_seen")
    parser.add_argument("--episodes", type=int, help="N spread evenly over the split (default 400)")
    parser.add_argument("--kind", help="instead: the episodes of this kind of building (airport, ...)")
    parser.add_argument("--every", type=int, default=1, help="with --kind: every k-th of them")
    parser.add_argument("--agent-set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--sensor", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument(
        "--true-reads", action="store_true", help="an ablation: the agent is given every hint's true arrow"
    )
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.kind is not None and args.episodes is not None:
        raise SystemExit("rule_reads: give --episodes or --kind (with --every), not both")
    if args.kind is None and args.every != 1:
        raise SystemExit("rule_reads: --every goes with --kind")
    args.episodes = 400 if args.episodes is None else args.episodes
    if args.episodes < 1 or args.every < 1 or args.workers < 1:
        raise SystemExit("rule_reads: --episodes, --every and --workers must be >= 1")
    try:
        agent_options = parse_assignments(args.agent_set, "--agent-set")
        sensor = parse_assignments(args.sensor, "--sensor")
    except SignnavError as error:
        raise SystemExit(f"rule_reads: {error}") from None
    hint_fields = {f.name for f in fields(HintConfig)}
    for name in sensor:  # the camera is the agent's too: its config would have to change with it
        if name not in hint_fields:
            raise SystemExit(
                f"rule_reads: --sensor {name}: not a HintConfig field ({', '.join(sorted(hint_fields))})"
            )
    try:  # every mistake named in one line before any work starts
        check_seed(args.seed)
        dataset = Dataset(args.data)
        split = dataset.episodes(args.split)
        sim_config(width=128, **sensor)
        min_score = make_agent("rule", **agent_options).config.min_read_score
    except (SignnavError, TypeError, ValueError) as error:
        raise SystemExit(f"rule_reads: {error}") from None
    kinds = dataset.scene_kinds()
    ids = [e.episode_id for e in split]
    if args.kind is not None:
        scenes = {e.episode_id: e.scene_id for e in split}
        ids = [i for i in ids if kinds.get(scenes[i]) == args.kind][:: args.every]
        if not ids:
            raise SystemExit(f"rule_reads: no {args.kind!r} episodes in {args.split}")
    else:
        ids = spread_evenly(ids, args.episodes)
    setup = {
        "data": args.data,
        "split": args.split,
        "seed": args.seed,
        "agent": agent_options,
        "sensor": sensor,
        "true_reads": args.true_reads,
    }
    chosen = set(ids)
    jobs = [(setup, chunk) for chunk in scene_chunks([e for e in split if e.episode_id in chosen])]
    results = sorted(map_chunks(run_episodes, jobs, args.workers), key=lambda r: r["episode_id"])
    summary = {
        "setup": {**setup, "episodes": len(ids), "kind": args.kind},
        **summarise(results, kinds, min_score),
    }
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
