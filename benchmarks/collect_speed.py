"""Frames per second of expert collection (teacher forcing) in one process, and the frame store's size: JSON.

    NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 .venv/bin/python benchmarks/collect_speed.py --data runs/lsi \
        --width 64 --episodes 40

Two ways to run the same episodes, in scene order, on one core:

- ``lockstep``: :func:`signnav.training.data.collect_chunk`, the library's path: a chunk's episodes (all of
  one scene) step together, their frames rendered in one batched call (chunks of ``--chunk`` episodes);
- ``env``: one ``SignNavEnv``, episode after episode (``reset(options={"episode_id": ...})``, then the
  oracle's action from ``info`` until the end), its observations copied as collection would.

Two episode sets of the train split: the first ``--episodes`` of one scene, and as many spread over
several scenes (an equal share of the first ``--scenes`` scenes). Both include loading the scenes and
computing the goals' geodesic fields; the renderer's kernels are compiled first, on one short episode.
``one_scene_warm`` runs the one-scene set again in the same process, its scene loaded and its goals' fields
made (as for most chunks of a whole split, where a building's 500 episodes share its 18 to 28
destinations): rendering and stepping alone. Then the one-scene sequences go into a
:class:`~signnav.training.store.FrameStore` in a temporary folder (``store_add``: writing them; ``store``:
bytes per frame on disk) and :func:`~signnav.training.batches.episode_batches` reads them back as padded
batches (``batches_from_store``; its frames include the context steps).

Every rate comes as frames per wall second and per CPU second of this process: on a machine that other
jobs share, the second does not depend on them.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

import numba
import numpy as np

from signnav.env.config import EnvConfig, sim_config
from signnav.env.data import Dataset
from signnav.env.signnav_env import SignNavEnv
from signnav.runs.rollout import episode_seed
from signnav.training import data as collection
from signnav.training.batches import episode_batches
from signnav.training.data import CollectJob, collect_chunk
from signnav.training.store import FrameStore


def by_lockstep(root: str, ids: list[list[int]], sim, chunk: int, warm: bool = False) -> int:
    if not warm:
        collection._WORKER.clear()  # a fresh worker: its scenes and goal fields are made inside the timing
    frames = 0
    for scene_ids in ids:
        for start in range(0, len(scene_ids), chunk):
            job = CollectJob(root, "train", tuple(scene_ids[start : start + chunk]), sim)
            frames += sum(len(s) for s in collect_chunk(job))
    return frames


def by_env(root: str, ids: list[list[int]], sim, env: SignNavEnv | None = None) -> int:
    env = env or SignNavEnv(EnvConfig(root, "train", max_scenes=2, sim=sim))
    frames = 0
    for episode_id in (i for scene_ids in ids for i in scene_ids):
        episode = env.episode_list[env.index_of(episode_id)]
        observation, info = env.reset(seed=episode_seed(0, episode), options={"episode_id": episode_id})
        steps = []
        while True:
            steps.append({k: np.array(v) for k, v in observation.items()})
            observation, _, terminated, truncated, info = env.step(info["oracle_action"])
            if terminated or truncated:
                break
        frames += len(steps)
    return frames


def timed(fn, *args) -> dict[str, float]:
    """Frames, wall seconds, and CPU seconds of this process: on a busy machine (other jobs on the core)
    frames per CPU second is the figure that does not depend on them."""
    begin, cpu = time.perf_counter(), time.process_time()
    frames = fn(*args)
    seconds, cpu_seconds = time.perf_counter() - begin, time.process_time() - cpu
    return {
        "frames": frames,
        "seconds": round(seconds, 2),
        "frames_per_s": round(frames / seconds, 1),
        "cpu_seconds": round(cpu_seconds, 2),
        "frames_per_cpu_s": round(frames / cpu_seconds, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True)
    parser.add_argument("--width", type=int, default=64)
    parser.add_argument("--crop", type=int, default=64, help="hint crop side, pixels")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--scenes", type=int, default=8)
    parser.add_argument("--chunk", type=int, nargs="+", default=[1, 8, 16, 40])
    args = parser.parse_args()
    sim = sim_config(width=args.width, crop_size=args.crop)
    episodes = Dataset(args.data).episodes("train")
    scenes: dict[str, list[int]] = {}
    for e in episodes:
        scenes.setdefault(e.scene_id, []).append(e.episode_id)
    first = next(iter(scenes.values()))
    one_scene = [first[: args.episodes]]
    share = max(1, args.episodes // args.scenes)
    several = [ids[:share] for ids in list(scenes.values())[: args.scenes]]
    by_lockstep(args.data, [first[:1]], sim, 1)  # compile the kernels
    out: dict[str, object] = {
        "width": args.width,
        "crop": args.crop,
        "numba_threads": numba.get_num_threads(),
    }
    for name, ids in (("one_scene", one_scene), ("several_scenes", several)):
        out[name] = {"episodes": sum(map(len, ids)), "env": timed(by_env, args.data, ids, sim)}
        for chunk in args.chunk:
            out[name][f"lockstep_chunk_{chunk}"] = timed(by_lockstep, args.data, ids, sim, chunk)
    env = SignNavEnv(EnvConfig(args.data, "train", max_scenes=2, sim=sim))
    by_env(args.data, one_scene, sim, env)
    warm = out["one_scene_warm"] = {"env": timed(by_env, args.data, one_scene, sim, env)}
    for chunk in (min(args.chunk), max(args.chunk)):
        by_lockstep(args.data, one_scene, sim, chunk)
        warm[f"lockstep_chunk_{chunk}"] = timed(by_lockstep, args.data, one_scene, sim, chunk, True)
    sequences = collect_chunk(CollectJob(args.data, "train", tuple(one_scene[0]), sim))
    with tempfile.TemporaryDirectory() as folder:
        store = FrameStore(folder, data=args.data, split="train", sim=sim)

        def add() -> int:
            store.add(sequences, tag="expert")
            return store.frames

        out["store_add"] = timed(add)
        out["store"] = store.describe()
        batches = episode_batches(store, 1024, np.random.default_rng(0), max_len=64, context=7, epochs=1)
        out["batches_from_store"] = timed(lambda: sum(int(b["mask"].sum()) for b in batches))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
