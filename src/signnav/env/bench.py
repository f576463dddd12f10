"""``signnav bench sim``: how fast the simulator is, as a JSON object anyone can rerun and compare.

On the largest building of a dataset (by default the ``bench`` preset, two lsi-sized buildings, built once
into a cache folder), from one process pinned to one core (numba with one thread), it measures RGB-D frames
per second of the fast and the mesh renderer at 128 x 128 and 224 x 224 over poses along the episodes'
reference paths, and the environment's steps per second with hints, following the oracle (its goal fields
computed beforehand, as they are after the first episode to each goal). Then, on two cores, the batched
renderer's frames per second and the batched environment's steps per second. It also reports how well the two
renderers agree on the poses (the fraction of depth pixels within 1 % of the mesh's depth, and the mean RGB
difference), and how long one goal's geodesic field takes.
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np

from signnav.env.data import Dataset
from signnav.env.signnav_env import SignNavEnv
from signnav.env.vector import BatchedSignNavEnv
from signnav.errors import SignnavError
from signnav.signage.world import signs_have_labels
from signnav.sim.camera import CameraConfig
from signnav.sim.render_fast import FastRenderer
from signnav.sim.render_mesh import MeshRenderer

BENCH_POSES = 200
BATCH = 32


def bench_sim(
    data: str | os.PathLike[str] | None = None,
    cache: str | os.PathLike[str] = "runs/bench",
    scene_id: str | None = None,
    seconds: float = 3.0,
) -> dict[str, Any]:
    """Measure the simulator (see the module); returns the JSON-ready figures."""
    if seconds <= 0:
        raise SignnavError(f"--seconds must be > 0, got {seconds}")
    root = Path(data) if data is not None else _bench_dataset(Path(cache))
    dataset = Dataset(root, max_scenes=2)
    scenes = {s["id"]: s for s in dataset.manifest.get("scenes", [])}
    if scene_id is None:
        scene_id = max(scenes, key=lambda k: scenes[k]["floor_area_m2"])
    elif scene_id not in scenes:
        raise SignnavError(f"{root}: no scene {scene_id!r}; scenes are {', '.join(sorted(scenes))}")
    split, episodes = _episodes_in(dataset, scene_id)
    from signnav.scenes.io import load_scene

    scene = load_scene(dataset.scene_path(scene_id))
    labels = signs_have_labels(scene)
    poses = _poses(episodes)
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    result: dict[str, Any] = {
        "scene_id": scene_id,
        "floor_area_m2": round(float(scene.plan.floor_area_m2), 1),
        "data": str(root),
        "cpu": platform.processor() or platform.machine(),
        "cores_available": len(cores) or os.cpu_count(),
        "seconds_per_measurement": seconds,
    }
    _pin(cores[:1], 1)
    for size in (128, 224):
        camera = CameraConfig(width=size, height=size)
        fast = FastRenderer(scene, camera, labels=labels)
        mesh = MeshRenderer.from_scene(scene, camera, labels=labels)
        result[f"fast_rgbd_fps_{size}"] = round(_fps(fast.render, poses, seconds), 1)
        result[f"mesh_rgbd_fps_{size}"] = round(_fps(mesh.render, poses, seconds), 1)
        if size == 128:
            result["segments"] = fast.segment_count
            result["triangles"] = mesh.triangle_count
            agree, rgb_diff = _agreement(fast, mesh, poses[:50])
            result["depth_agreement_1pct"] = round(agree, 5)
            result["rgb_mean_abs_diff"] = round(rgb_diff, 5)
    result["goal_field_s"] = round(_field_seconds(dataset, scene_id, episodes), 3)
    result["env_steps_per_s_128"] = round(_env_steps(root, split, episodes, seconds), 1)
    result["env_to_fast_ratio_128"] = round(result["env_steps_per_s_128"] / result["fast_rgbd_fps_128"], 3)
    if len(cores) >= 2:
        _pin(cores[:2], 2)
        fast = FastRenderer(scene, CameraConfig(), labels=labels)
        batch = np.array([poses[i % len(poses)] for i in range(BATCH)])
        result["batched_rgbd_fps_128_2cores"] = round(_batch_fps(fast, batch, seconds), 1)
        result["batched_env_steps_per_s_128_2cores"] = round(_batched_env_steps(root, split, seconds), 1)
    else:
        result["batched_rgbd_fps_128_2cores"] = None
        result["note"] = "one core only: the two-core figures were not measured"
    _pin(cores, len(cores) or 1)
    return result


def _bench_dataset(cache: Path) -> Path:
    """The bench preset's dataset in ``cache``, built there the first time."""
    from signnav.datasets import BuildConfig, build_dataset, read_manifest

    if (cache / "manifest.json").exists():
        if read_manifest(cache).get("preset") != "bench":
            raise SignnavError(
                f"{cache}: holds another dataset than the bench preset; pass --cache elsewhere"
            )
        return cache
    build_dataset(BuildConfig(preset="bench", out=cache, seed=0, workers=2, progress=False, pictures=False))
    return cache


def _episodes_in(dataset: Dataset, scene_id: str):
    for split in ("val_seen", "val_unseen", "train"):
        try:
            episodes = [e for e in dataset.episodes(split) if e.scene_id == scene_id]
        except SignnavError:
            continue
        if episodes:
            return split, episodes
    raise SignnavError(f"{dataset.root}: no episodes in scene {scene_id}")


def _poses(episodes) -> np.ndarray:
    """Poses along the reference paths, looking along them."""
    rng = np.random.default_rng(0)
    poses = []
    for _ in range(BENCH_POSES):
        path = episodes[int(rng.integers(len(episodes)))].reference_path
        i = int(rng.integers(len(path) - 1))
        d = path[i + 1] - path[i]
        poses.append((path[i, 0], path[i, 1], float(np.arctan2(d[1], d[0]))))
    return np.array(poses)


def _pin(cores: list[int], threads: int) -> None:
    if cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, set(cores))
    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))


def _fps(render, poses: np.ndarray, seconds: float) -> float:
    for pose in poses[:20]:  # compile and warm caches
        render(pose)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for pose in poses:
            render(pose)
        count += len(poses)
    return count / (time.perf_counter() - start)


def _batch_fps(fast: FastRenderer, batch: np.ndarray, seconds: float) -> float:
    fast.render_batch(batch)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        fast.render_batch(batch)
        count += len(batch)
    return count / (time.perf_counter() - start)


def _agreement(fast: FastRenderer, mesh: MeshRenderer, poses: np.ndarray) -> tuple[float, float]:
    """(fraction of depth pixels within 1 % of the mesh's, mean absolute RGB difference in levels)."""
    agree = total = 0
    rgb_diff = 0.0
    for pose in poses:
        rgb_a, a = fast.render(pose)
        rgb_b, b = mesh.render(pose)
        agree += int((np.abs(a - b) <= 0.01 * np.maximum(b, 1e-6)).sum())
        total += a.size
        rgb_diff += float(np.abs(rgb_a.astype(np.int16) - rgb_b.astype(np.int16)).mean())
    return agree / total, rgb_diff / len(poses)


def _field_seconds(dataset: Dataset, scene_id: str, episodes) -> float:
    """Seconds to compute one goal's geodesic field in the scene (the first episode's goal)."""
    from signnav.navigation.paths import geodesic_field
    from signnav.sim.simulator import SimConfig

    grid = dataset.assets(scene_id, SimConfig()).grid
    start = time.perf_counter()
    geodesic_field(grid, np.asarray(episodes[0].goal.position)[:2])
    return time.perf_counter() - start


def _env_steps(root: Path, split: str, episodes, seconds: float) -> float:
    env = SignNavEnv(root, split=split)
    ids = [e.episode_id for e in episodes]
    for episode_id in ids:  # the goals' geodesic fields, once each, as after the first episode to each goal
        env.reset(options={"episode_id": episode_id})
    count, k = 0, 0
    _, info = env.reset(options={"episode_id": ids[0]})
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, info = env.step(info["oracle_action"])
        count += 1
        if terminated or truncated:
            k = (k + 1) % len(ids)
            _, info = env.reset(options={"episode_id": ids[k]})
    return count / (time.perf_counter() - start)


def _batched_env_steps(root: Path, split: str, seconds: float) -> float:
    env = BatchedSignNavEnv(root, split=split, num_envs=BATCH)
    fields = env.sims[0].fields
    for episode in env.episode_list:  # every goal's geodesic field, as after the first episode to each goal
        assets = env.dataset.assets(episode.scene_id, env.config)
        fields.field(episode.scene_id, assets.grid, np.asarray(episode.goal.position)[:2])
    _, infos = env.reset(seed=0)
    for _ in range(10):
        _, _, _, _, infos = env.step(infos["oracle_action"])
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, _, _, infos = env.step(infos["oracle_action"])
        count += BATCH
    return count / (time.perf_counter() - start)
