"""The episode metrics against hand-computed cases, the papers' formulas and a brute-force DTW."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from signnav.metrics import (
    clean_path,
    dtw,
    navigation_error,
    ndtw,
    oracle_success,
    path_length,
    sdtw,
    spl,
    success,
    trajectory_error,
)

# A reference 4 m east along y = 0, points 1 m apart (|R| = 5).
REFERENCE = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]])


def brute_force_dtw(a: np.ndarray, b: np.ndarray) -> float:
    """DTW by its recursive definition, memoised: the reference the vectorised one is checked against."""

    @functools.cache
    def cost(i: int, j: int) -> float:
        d = float(np.linalg.norm(a[i] - b[j]))
        if i == 0 and j == 0:
            return d
        options = []
        if i > 0:
            options.append(cost(i - 1, j))
        if j > 0:
            options.append(cost(i, j - 1))
        if i > 0 and j > 0:
            options.append(cost(i - 1, j - 1))
        return d + min(options)

    return cost(len(a) - 1, len(b) - 1)


# --- clean_path and path_length -----------------------------------------------------------------------------


def test_clean_path_drops_consecutive_repeats_only() -> None:
    positions = np.array([[0, 0], [0, 0], [0.25, 0], [0.25, 0], [0.25, 0], [0, 0], [0, 0]], dtype=float)
    np.testing.assert_array_equal(clean_path(positions), [[0, 0], [0.25, 0], [0, 0]])


def test_clean_path_of_an_agent_that_never_moves_is_its_start() -> None:
    np.testing.assert_array_equal(clean_path(np.zeros((7, 3))), np.zeros((1, 3)))


def test_path_length_sums_segments_in_2d_and_3d() -> None:
    assert path_length(np.array([[0, 0], [3, 4], [3, 0]], dtype=float)) == pytest.approx(9.0)
    assert path_length(np.array([[0, 0, 0], [1, 2, 2]], dtype=float)) == pytest.approx(3.0)
    assert path_length(np.array([[5.0, 5.0]])) == 0.0


# --- success, oracle success, navigation error --------------------------------------------------------------


def test_success_needs_stop_within_the_radius() -> None:
    goal = np.array([0.0, 0.0, 0.0])
    assert success(True, np.array([0.6, 0.8, 0.0]), goal)  # exactly 1 m away counts
    assert not success(True, np.array([0.6, 0.81, 0.0]), goal)
    assert not success(False, goal, goal)  # at the goal but never stopped
    assert success(True, np.array([1.5, 0.0, 0.0]), goal, radius=2.0)


def test_oracle_success_counts_any_point_of_the_path() -> None:
    goal = np.array([2.0, 1.5])
    assert oracle_success(REFERENCE, goal, radius=1.5)  # (2, 0) is 1.5 m away
    assert not oracle_success(REFERENCE, goal, radius=1.4)
    assert not oracle_success(REFERENCE[:1], goal)


def test_navigation_error_is_the_distance_function_at_the_final_position() -> None:
    def geodesic(xy: np.ndarray) -> float:  # a wall along x = 1 from y = -inf to 1: go around its end
        return float(np.hypot(*(xy - [1.0, 1.0])) + np.hypot(1.0, 1.0))

    assert navigation_error(np.array([2.0, 1.0]), geodesic) == pytest.approx(1.0 + math.sqrt(2.0))
    assert navigation_error(np.array([0.0, 0.0]), lambda xy: math.inf) == math.inf
    with pytest.raises(ValueError, match="distance"):
        navigation_error(np.array([0.0, 0.0]), lambda xy: -1.0)


# --- SPL ----------------------------------------------------------------------------------------------------


def test_spl_is_shortest_over_longest_when_successful() -> None:
    assert spl(True, 10.0, 12.5) == pytest.approx(0.8)
    assert spl(True, 10.0, 10.0) == pytest.approx(1.0)
    assert spl(True, 10.0, 9.0) == pytest.approx(
        1.0
    )  # a path shorter than the geodesic (cut corner) caps at 1
    assert spl(False, 10.0, 10.0) == 0.0


def test_spl_edge_cases() -> None:
    assert spl(True, 0.0, 0.0) == 1.0  # started on the goal and stopped there
    assert spl(True, 0.0, 2.0) == 0.0  # started on the goal and wandered
    assert spl(False, 0.0, 0.0) == 0.0
    for bad in ((-1.0, 2.0), (2.0, -1.0), (math.nan, 1.0), (1.0, math.inf)):
        with pytest.raises(ValueError, match="spl"):
            spl(True, *bad)


# --- DTW, NDTW, SDTW ----------------------------------------------------------------------------------------


def test_ndtw_of_the_reference_itself_is_one() -> None:
    assert dtw(REFERENCE, REFERENCE) == 0.0
    assert ndtw(REFERENCE, REFERENCE) == 1.0
    # Repeated points align to the same reference point at no cost.
    assert ndtw(np.repeat(REFERENCE, 3, axis=0), REFERENCE) == 1.0


def test_ndtw_of_a_parallel_path_by_hand() -> None:
    # Shifted 0.5 m north: each of the 5 reference points aligns with one path point 0.5 m away.
    shifted = REFERENCE + [0.0, 0.5]
    assert dtw(shifted, REFERENCE) == pytest.approx(2.5)
    assert ndtw(shifted, REFERENCE) == pytest.approx(math.exp(-2.5 / 5))
    assert ndtw(shifted, REFERENCE, threshold=3.0) == pytest.approx(math.exp(-2.5 / 15))


def test_ndtw_of_paths_of_different_lengths_by_hand() -> None:
    # A path with half the points (0, 2, 4): reference points 1 and 3 each align 1 m from the nearest path
    # point.
    sparse = REFERENCE[::2]
    assert dtw(sparse, REFERENCE) == pytest.approx(2.0)
    assert ndtw(sparse, REFERENCE) == pytest.approx(math.exp(-2.0 / 5))
    # The normalisation is by the reference's point count, so the metric is not symmetric.
    assert ndtw(REFERENCE, sparse) == pytest.approx(math.exp(-2.0 / 3))


def test_ndtw_of_an_agent_that_never_moves() -> None:
    start = REFERENCE[:1]
    assert dtw(start, REFERENCE) == pytest.approx(0 + 1 + 2 + 3 + 4)
    assert ndtw(start, REFERENCE) == pytest.approx(math.exp(-10.0 / 5))


def test_sdtw_is_ndtw_on_success_and_zero_otherwise() -> None:
    shifted = REFERENCE + [0.0, 0.5]
    assert sdtw(shifted, REFERENCE, succeeded=True) == pytest.approx(ndtw(shifted, REFERENCE))
    assert sdtw(shifted, REFERENCE, succeeded=False) == 0.0


@settings(max_examples=60, deadline=None)
@given(
    a=hnp.arrays(np.float64, st.tuples(st.integers(1, 7), st.just(2)), elements=st.floats(-5, 5)),
    b=hnp.arrays(np.float64, st.tuples(st.integers(1, 7), st.just(2)), elements=st.floats(-5, 5)),
)
def test_dtw_matches_the_recursive_definition(a: np.ndarray, b: np.ndarray) -> None:
    expected = brute_force_dtw(a, b)
    assert dtw(a, b) == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert dtw(b, a) == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_trajectory_error_of_the_reference_itself_is_zero() -> None:
    assert trajectory_error(REFERENCE, REFERENCE) == 0.0
    # Points between the reference's points lie on its polyline: still zero.
    assert trajectory_error(np.array([[0.5, 0.0], [3.7, 0.0]]), REFERENCE) == pytest.approx(0.0)


def test_trajectory_error_by_hand() -> None:
    # Distances to the polyline: 0.3 (above a segment), 0.4 (below a vertex),
    # 0.5 (past the end, 3-4-5 triangle).
    path = np.array([[1.5, 0.3], [2.0, -0.4], [4.3, 0.4]])
    expected = math.sqrt((0.3**2 + 0.4**2 + 0.5**2) / 3)
    assert trajectory_error(path, REFERENCE) == pytest.approx(expected)


def test_trajectory_error_uses_the_nearest_segment_of_a_bent_reference() -> None:
    ell = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]])
    # (3, 1) is 1 m from both legs; (5, 2) is 1 m east of the second leg; (2, -2) 2 m south of the first.
    path = np.array([[3.0, 1.0], [5.0, 2.0], [2.0, -2.0]])
    assert trajectory_error(path, ell) == pytest.approx(math.sqrt((1 + 1 + 4) / 3))


def test_trajectory_error_against_a_single_point_reference() -> None:
    path = np.array([[3.0, 4.0], [0.0, 0.0]])
    assert trajectory_error(path, np.array([[0.0, 0.0]])) == pytest.approx(math.sqrt(25 / 2))


# --- validation ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call",
    [
        lambda: path_length(np.zeros((0, 2))),
        lambda: path_length(np.zeros(3)),
        lambda: path_length(np.zeros((3, 4))),
        lambda: clean_path(np.zeros((0, 3))),
        lambda: ndtw(np.zeros((3, 2)), np.zeros((3, 3))),
        lambda: ndtw(np.zeros((3, 2)), np.zeros((0, 2))),
        lambda: ndtw(REFERENCE, REFERENCE, threshold=0.0),
        lambda: dtw(np.array([[0.0, math.nan]]), REFERENCE),
        lambda: sdtw(np.zeros((0, 2)), REFERENCE, succeeded=False),
        lambda: trajectory_error(np.zeros((2, 3)), REFERENCE),
        lambda: success(True, np.zeros(2), np.zeros(3)),
        lambda: success(True, np.zeros((1, 2)), np.zeros(2)),
        lambda: success(True, np.zeros(2), np.zeros(2), radius=-1.0),
        lambda: oracle_success(REFERENCE, np.zeros(3)),
    ],
)
def test_bad_inputs_fail_with_a_value_error(call) -> None:
    with pytest.raises(ValueError):
        call()
