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
