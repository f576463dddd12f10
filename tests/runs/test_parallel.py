"""The parallel episode map: one thread of numba and of torch per worker, in this process too."""

from __future__ import annotations

import numba
import pytest

from signnav.runs.parallel import map_chunks


def _thread_counts(job: int) -> list[tuple[int, int, int]]:
    import torch

    return [(job, numba.get_num_threads(), torch.get_num_threads())]


def test_chunks_run_here_with_one_thread_each_and_the_pools_are_given_back() -> None:
    torch = pytest.importorskip("torch")
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here: nothing to check")
    torch.set_num_threads(2)
    numba.set_num_threads(2)
    try:
        assert list(map_chunks(_thread_counts, [0, 1], workers=1)) == [(0, 1, 1), (1, 1, 1)]
        assert (numba.get_num_threads(), torch.get_num_threads()) == (2, 2)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


def test_a_worker_whose_script_imported_numba_first_can_still_compile() -> None:
    """A spawned worker imports the parent's script before its initializer runs; where that script imports
    numba at its top (benchmarks/start_vs_rule.py does), a numba function compiled in the worker after
    ``one_thread_per_worker`` must not fail on NUMBA_NUM_THREADS changing under numba's launched threads."""
    import subprocess
    import sys

    code = (
        "import numba\n"
        "numba.get_num_threads()\n"
        "from signnav.runs.parallel import one_thread_per_worker\n"
        "one_thread_per_worker()\n"
        "f = numba.njit(lambda x: x + 1)\n"
        "print(f(1), numba.get_num_threads())\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-500:]
    assert done.stdout.split() == ["2", "1"]
