"""Frames, units, poses and angle helpers: the conventions of signnav, written once.

- Units are metres and radians everywhere; a name carries its unit where it is not one of those
  (``hfov_deg``, ``area_m2``).
- World frame: x east, y north, z up. The floor of a storey is at z = 0.
- Heading: counter-clockwise from +x, in radians. A 2-D pose is ``(x, y, heading)``.
- Camera: pinhole, square pixels, image rows top to bottom, depth along the optical axis.
- A vertical sign face looks along its ``normal_heading`` (the direction from the face towards a reader
  standing in front of it). For a reader facing the sign, the face's image runs left to right along the
  world direction ``normal_heading + pi / 2`` and top to bottom along -z.
- Actions, as in VLN-CE: 0 STOP, 1 MOVE_FORWARD 0.25 m, 2 TURN_LEFT 15 degrees, 3 TURN_RIGHT 15 degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np


class Action(IntEnum):
    """The discrete actions of VLN-CE and the paper."""

    STOP = 0
    MOVE_FORWARD = 1
    TURN_LEFT = 2
    TURN_RIGHT = 3


FORWARD_STEP_M = 0.25
TURN_ANGLE = math.radians(15.0)


@dataclass(frozen=True)
class Pose2:
    """A pose on the floor: position in metres (world frame) and heading in radians."""

    x: float
    y: float
    heading: float

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y], dtype=np.float64)


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (or an array of angles) into [-pi, pi)."""
    wrapped = (np.asarray(angle, dtype=np.float64) + math.pi) % (2.0 * math.pi) - math.pi
    wrapped = np.where(wrapped >= math.pi, wrapped - 2.0 * math.pi, wrapped)  # rounding can land on +pi
    return float(wrapped) if wrapped.ndim == 0 else wrapped


def round_heading(heading: float, ndigits: int = 4) -> float:
    """A heading wrapped into [-pi, pi) and rounded towards zero, so that rounding keeps it in range."""
    scale = 10.0**ndigits
    return math.trunc(float(wrap_angle(heading)) * scale) / scale


def heading_vector(heading: float) -> np.ndarray:
    """Unit vector (x, y) pointing along ``heading``."""
    return np.array([math.cos(heading), math.sin(heading)], dtype=np.float64)


def heading_of(vector: np.ndarray) -> float:
    """Heading (radians, counter-clockwise from +x) of a 2-D vector."""
    return math.atan2(float(vector[1]), float(vector[0]))


def to_xyz(points_xy: np.ndarray, z: float = 0.0) -> np.ndarray:
    """Lift (N, 2) floor points to (N, 3) world points at height ``z``."""
    points_xy = np.asarray(points_xy, dtype=np.float64)
    return np.column_stack([points_xy, np.full(len(points_xy), z)])


def polyline_length(points: np.ndarray) -> float:
    """Length of a polyline of shape (N, 2) or (N, 3); 0 for fewer than two points."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def resample_polyline(points: np.ndarray, spacing: float) -> np.ndarray:
    """Resample a polyline at equal arc-length steps of about ``spacing`` metres.

    The first and last points are kept; the step is adjusted so that it divides the length evenly.
    """
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 2:
        return points.copy()
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    points, cum = points[keep], np.concatenate([[0.0], np.cumsum(seg[seg > 1e-9])])
    total = cum[-1]
    if total < 1e-9:
        return points[:1].copy()
    count = max(1, int(round(total / spacing)))
    s = np.linspace(0.0, total, count + 1)
    return np.column_stack([np.interp(s, cum, points[:, k]) for k in range(points.shape[1])])


def face_right_heading(normal_heading: float) -> float:
    """World heading of a sign face's image x axis (left to right, as seen by a reader facing it)."""
    return normal_heading + math.pi / 2.0
