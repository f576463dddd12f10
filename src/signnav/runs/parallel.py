"""A map over episodes in parallel: local processes or a Ray cluster, the same results either way.

Work is cut into chunks of episodes of one scene each (:func:`scene_chunks`), so that a worker loads a scene
once per chunk; ``fn(chunk)`` runs in a worker and returns a list of results, which come back as chunks
finish (in no fixed order: key them by episode). Each worker runs one thread of numba and of torch, so that
``workers`` processes use ``workers`` cores and do not fight over them; with ``workers=1`` the chunks run in
this process, with both pools at one thread while each runs.

    for record in map_chunks(run_chunk, scene_chunks(episodes, job), workers=2):
        ...
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from signnav.episodes.format import Episode
from signnav.errors import SignnavError

Job = TypeVar("Job")
Result = TypeVar("Result")
CHUNK_EPISODES = 8
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
TORCH_THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS")


def scene_chunks(episodes: Sequence[Episode], size: int = CHUNK_EPISODES) -> list[list[int]]:
    """Episode ids in chunks of at most ``size``, each of one scene, scenes in the order they first come."""
    if size < 1:
        raise ValueError(f"chunk size must be at least 1, got {size}")
    by_scene: dict[str, list[int]] = {}
    for episode in episodes:
        by_scene.setdefault(episode.scene_id, []).append(episode.episode_id)
    return [ids[i : i + size] for ids in by_scene.values() for i in range(0, len(ids), size)]


def map_chunks(
    fn: Callable[[Job], list[Result]],
    jobs: Sequence[Job],
    workers: int = 1,
    ray: str | None = None,
) -> Iterator[Result]:
    """``fn(job)`` for every job, its results yielded as each job finishes: in this process
    (``workers == 1``), in ``workers`` spawned processes, or on Ray (``ray``: a cluster's address, or
    "local" to start one here with ``workers`` CPUs). ``fn`` must be importable (a module-level function)."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SignnavError(f"workers must be an integer >= 1, got {workers!r}")
    if not jobs:
        return
    if ray is not None:
        yield from _map_ray(fn, jobs, workers, ray)
    elif workers == 1:
        for job in jobs:
            with one_thread_here():
                results = fn(job)
            yield from results
    else:
        context = multiprocessing.get_context("spawn")
        with context.Pool(min(workers, len(jobs)), initializer=one_thread_per_worker) as pool:
            for results in pool.imap_unordered(fn, jobs):
                yield from results


def one_thread_per_worker() -> None:
    """Set numba's and torch's thread pools to one thread in this (worker) process.

    NUMBA_NUM_THREADS is set only where numba is not imported yet (a spawned worker imports the parent's
    main script first, and a script may import numba at its top): numba rereads it at every compilation
    and, once its threads are launched, refuses a value other than the one it started with."""
    import sys

    for name in THREAD_VARIABLES:
        if name != "NUMBA_NUM_THREADS" or "numba" not in sys.modules:
            os.environ[name] = "1"
    import numba

    numba.set_num_threads(1)

    if "torch" in sys.modules:  # already imported (fork, or a Ray worker that ran torch): set it directly
        sys.modules["torch"].set_num_threads(1)


@contextlib.contextmanager
def one_thread_here() -> Iterator[None]:
    """numba's and torch's thread pools at one thread in this process while the block runs, then as they
    were. Rendering (numba) and a model (torch) in one process, each with a pool of all the cores, ran about
    a sixth as fast as with one thread each (DAgger collection at 19 steps/s against 110, 2026-12-15)."""
    import sys

    import numba

    saved_numba = numba.get_num_threads()
    torch = sys.modules.get("torch")
    saved_torch = torch.get_num_threads() if torch is not None else None
    # A torch first imported inside the block starts with one thread. (Not NUMBA_NUM_THREADS: numba rereads
    # it and refuses a value other than the one its running threads were launched with.)
    saved_env = {name: os.environ.get(name) for name in TORCH_THREAD_VARIABLES}
    for name in TORCH_THREAD_VARIABLES:
        os.environ[name] = "1"
    numba.set_num_threads(1)
    if torch is not None:
        torch.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(saved_numba)
        if torch is not None and saved_torch is not None:
            torch.set_num_threads(saved_torch)
        for name, value in saved_env.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _map_ray(
    fn: Callable[[Any], list[Any]], jobs: Sequence[Any], workers: int, address: str
) -> Iterator[Any]:
    try:
        import ray
    except ImportError:
        raise SignnavError("Ray is not installed: pip install 'signnav[ray]' (or pip install ray)") from None
    if not ray.is_initialized():
        if address == "local":
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            try:
                ray.init(address=address, include_dashboard=False, log_to_driver=False)
            except (ConnectionError, ValueError, RuntimeError) as error:
                raise SignnavError(f"cannot reach the Ray cluster at {address}: {error}") from None

    def run(job: Any) -> list[Any]:
        one_thread_per_worker()
        return fn(job)

    remote = ray.remote(num_cpus=1)(run)
    pending = [remote.remote(job) for job in jobs]
    while pending:
        finished, pending = ray.wait(pending, num_returns=1)
        for results in ray.get(finished):
            yield from results
