"""The conventions of geometry.py: angle wrapping, headings, polyline resampling and sign-face axes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from signnav.geometry import (
    Pose2,
    face_right_heading,
    heading_of,
    heading_vector,
    polyline_length,
    resample_polyline,
    to_xyz,
    wrap_angle,
)


def test_wrap_angle_lands_in_half_open_range_and_keeps_the_direction() -> None:
    rng = np.random.default_rng(0)
    angles = rng.uniform(-50.0, 50.0, 2000)
    wrapped = wrap_angle(angles)
    assert wrapped.shape == angles.shape
    assert np.all(wrapped >= -math.pi) and np.all(wrapped < math.pi)
    # Same direction: the difference is a whole number of turns.
    turns = (angles - wrapped) / (2 * math.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-9)


def test_wrap_angle_is_the_identity_inside_the_range_and_maps_pi_to_minus_pi() -> None:
    inside = np.linspace(-math.pi, math.pi, 101)[:-1]
    np.testing.assert_allclose(wrap_angle(inside), inside, atol=1e-12)
    assert wrap_angle(0.0) == 0.0
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)
    assert isinstance(wrap_angle(7.0), float)


def test_wrap_angle_just_below_minus_pi_stays_in_range() -> None:
    angle = np.nextafter(-math.pi, -np.inf)
    assert -math.pi <= wrap_angle(angle) < math.pi


@pytest.mark.parametrize(
    ("heading", "vector"),
    [(0.0, (1.0, 0.0)), (math.pi / 2, (0.0, 1.0)), (math.pi, (-1.0, 0.0)), (-math.pi / 2, (0.0, -1.0))],
)
def test_heading_is_counter_clockwise_from_east(heading: float, vector: tuple[float, float]) -> None:
    np.testing.assert_allclose(heading_vector(heading), vector, atol=1e-12)
    assert wrap_angle(heading_of(np.array(vector)) - heading) == pytest.approx(0.0, abs=1e-12)


def test_heading_of_inverts_heading_vector() -> None:
    headings = np.random.default_rng(1).uniform(-math.pi, math.pi, 50)
    for h in headings:
        assert heading_of(3.5 * heading_vector(h)) == pytest.approx(h, abs=1e-12)


def test_pose_position_and_to_xyz() -> None:
    np.testing.assert_array_equal(Pose2(1.5, -2.0, 0.3).position, [1.5, -2.0])
    lifted = to_xyz(np.array([[1.0, 2.0], [3.0, 4.0]]), z=0.5)
    np.testing.assert_array_equal(lifted, [[1.0, 2.0, 0.5], [3.0, 4.0, 0.5]])


def test_face_right_heading_is_the_readers_right() -> None:
    # A face turned south (normal -pi/2) is read by someone standing south of it looking north: their right
    # hand points east.
    assert wrap_angle(face_right_heading(-math.pi / 2)) == pytest.approx(0.0, abs=1e-12)
    # A face turned east is read looking west; the reader's right is north.
    assert wrap_angle(face_right_heading(0.0)) == pytest.approx(math.pi / 2)
    # In general: the reader looks along normal + pi, and their right is that heading turned clockwise.
    for normal in np.linspace(-3.0, 3.0, 13):
        gaze = normal + math.pi
        assert wrap_angle(face_right_heading(normal) - (gaze - math.pi / 2)) == pytest.approx(0.0, abs=1e-12)


def test_polyline_length() -> None:
    assert polyline_length(np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]])) == pytest.approx(11.0)
    assert polyline_length(np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 2.0]])) == pytest.approx(3.0)
    assert polyline_length(np.zeros((1, 2))) == 0.0
    assert polyline_length(np.zeros((0, 2))) == 0.0


def test_resample_keeps_the_endpoints_and_steps_evenly_along_a_line() -> None:
    points = np.array([[0.0, 0.0], [10.1, 0.0]])
    out = resample_polyline(points, 0.25)
    np.testing.assert_array_equal(out[0], points[0])
    np.testing.assert_allclose(out[-1], points[-1], atol=1e-12)
    steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    # 10.1 m does not divide into 0.25 m steps: the step is adjusted so that every step is the same.
    assert len(out) == round(10.1 / 0.25) + 1
    np.testing.assert_allclose(steps, 10.1 / (len(out) - 1))
    assert abs(steps[0] - 0.25) < 0.25 / len(out)


def test_resample_walks_around_corners_at_the_spacing_in_arc_length() -> None:
    points = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [0.0, 4.0]])
    out = resample_polyline(points, 0.5)
    np.testing.assert_allclose(out[[0, -1]], points[[0, -1]], atol=1e-12)
    assert len(out) == 21  # 10 m at 0.5 m
    # Every point lies on the polyline; the corners are kept because they fall on whole steps.
    for corner in points[1:3]:
        assert np.min(np.linalg.norm(out - corner, axis=1)) < 1e-9
    steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    np.testing.assert_allclose(steps, 0.5)


def test_resample_drops_repeated_points_and_handles_degenerate_input() -> None:
    points = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    out = resample_polyline(points, 0.25)
    np.testing.assert_allclose(out[:, 0], np.linspace(0.0, 1.0, 5))
    assert len(resample_polyline(np.array([[2.0, 3.0], [2.0, 3.0]]), 0.25)) == 1
    np.testing.assert_array_equal(resample_polyline(np.array([[2.0, 3.0]]), 0.25), [[2.0, 3.0]])
    # Shorter than one step: just the two ends.
    np.testing.assert_allclose(
        resample_polyline(np.array([[0.0, 0.0], [0.1, 0.0]]), 0.25), [[0, 0], [0.1, 0]]
    )


def test_resample_keeps_z() -> None:
    out = resample_polyline(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]), 0.5)
    np.testing.assert_allclose(out, [[0, 0, 1], [0.5, 0, 1], [1, 0, 1]])
