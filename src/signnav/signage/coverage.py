"""Signage coverage: does every choice along a reference path have a sign that tells the way?

For every decision point with a choice that a reference path passes (it enters the decision area, the part
of the disc of ``radius`` around the centre that no wall hides from it, and did not start within the disc;
"before the decision point" is the path up to where it comes nearest the centre on that pass; a path that
comes in and goes out by the same branch only brushes the area and is not counted), a face of that
decision point turned to the approach the path comes by (one that is within reading distance of the path
before the decision point, in line of sight, and facing it within ``facing_deg``) must show, in its row
for the destination, the arrow that the path takes there as its reader sees it: the path's turn relative
to the face's reading heading (the same class, or a neighbouring class when the turn lies within
``tolerance_deg`` of the boundary between the two).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from signnav.geometry import heading_vector, wrap_angle
from signnav.navigation.grid import NavGrid
from signnav.scenes.semantics import DecisionPoint, Scene, SignFace
from signnav.signage.arrows import approach_of, arrow_class, entry_index, exit_branch, path_turn


@dataclass
class CoverageReport:
    """Counts of choices along reference paths that signs cover, and the first few that they miss."""

    choices: int = 0
    covered: int = 0
    failures: list[dict] = field(default_factory=list)

    @property
    def ratio(self) -> float:
        return 1.0 if self.choices == 0 else self.covered / self.choices

    def add(self, other: CoverageReport, keep: int = 20) -> None:
        self.choices += other.choices
        self.covered += other.covered
        self.failures.extend(other.failures[: max(0, keep - len(self.failures))])


def path_coverage(
    scene: Scene,
    grid: NavGrid,
    path: np.ndarray,
    place: str,
    reading_distance: float = 10.0,
    facing_deg: float = 75.0,
    tolerance_deg: float = 15.0,
) -> CoverageReport:
    """Coverage of one reference path (N, 2 or 3) to ``place`` by the scene's signs."""
    path = np.asarray(path, dtype=np.float64)[:, :2]
    report = CoverageReport()
    faces_by_point: dict[int, list[SignFace]] = {}
    for face in scene.sign_faces:
        if face.decision_point is not None:
            faces_by_point.setdefault(face.decision_point, []).append(face)
    for point in scene.decision_points:
        if not point.has_choice:
            continue
        centre = np.asarray(point.position)
        entry = entry_index(path, centre, point.radius, grid)
        if entry is None or entry == 0 or np.linalg.norm(path[0] - centre) <= point.radius:
            continue  # never there, or starting at it: no way there to have read a sign on
        way_in = approach_of(path, entry, centre, point.approaches, point.radius)
        if way_in is not None and way_in == exit_branch(path, entry, centre, point.radius, point.approaches):
            # In and out by the same way: it brushes the area's rim, it does not pass the decision point.
            continue
        report.choices += 1
        problem = _check_faces(
            grid,
            path,
            entry,
            place,
            point,
            faces_by_point.get(point.index, []),
            reading_distance,
            facing_deg,
            tolerance_deg,
        )
        if problem is None:
            report.covered += 1
        else:
            report.failures.append({"decision_point": point.index, "place": place, "problem": problem})
    return report


def _check_faces(
    grid: NavGrid,
    path: np.ndarray,
    entry: int,
    place: str,
    point: DecisionPoint,
    faces: list[SignFace],
    reading_distance: float,
    facing_deg: float,
    tolerance_deg: float,
) -> str | None:
    """None if a face legible from the path before the decision point shows the way, else why not."""
    problem = "no face legible from the path"
    centre = np.asarray(point.position)
    # The path before the decision point: up to where it comes nearest the centre on this
    # pass, where it decides.
    distance = np.linalg.norm(path - centre, axis=1)
    outside = np.flatnonzero(distance[entry:] > point.radius)
    end = entry + (int(outside[0]) if len(outside) else len(path) - entry)
    nearest = entry + int(np.argmin(distance[entry:end]))
    for face in faces:
        if not _legible_from(grid, face, path[: nearest + 1], reading_distance, facing_deg):
            continue
        turn = path_turn(
            path, centre, point.radius, face.normal_heading + math.pi, grid=grid, branches=point.approaches
        )
        arrow = face.arrow_for(place)
        if arrow in _acceptable_arrows(turn, tolerance_deg):
            return None
        problem = f"face {face.index} shows {arrow} but the path goes {arrow_class(turn)}"
    return problem


def _legible_from(
    grid: NavGrid, face: SignFace, points: np.ndarray, reading_distance: float, facing_deg: float
):
    centre = np.asarray(face.center[:2])
    offset = points - centre
    distance = np.linalg.norm(offset, axis=1)
    normal = heading_vector(face.normal_heading)
    cos_facing = (offset @ normal) / np.maximum(distance, 1e-9)
    candidates = points[(distance <= reading_distance) & (cos_facing >= math.cos(math.radians(facing_deg)))]
    if len(candidates) == 0:
        return False
    # Sight is checked to a point just in front of a wall face, so that its own wall does not hide it.
    target = centre + 0.1 * normal if face.mount == "wall" else centre
    return bool(grid.line_of_sight(candidates, np.repeat(target[None], len(candidates), axis=0)).any())


def _acceptable_arrows(turn: float, tolerance_deg: float) -> set[str]:
    tol = math.radians(tolerance_deg)
    return {
        arrow_class(turn),
        arrow_class(float(wrap_angle(turn + tol))),
        arrow_class(float(wrap_angle(turn - tol))),
    }
