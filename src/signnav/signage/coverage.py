"""Signage coverage: does every choice along a reference path have a sign that tells the way?

For every decision point with a choice that a reference path passes (it enters the decision area, and did
not start inside it), a face turned to the approach the path comes by must be within reading distance of
the path before the decision point, in line of sight, facing it, and its row for the destination must
show the arrow that the path takes there (the same class, or a neighbouring class when the path's turn lies
within ``tolerance_deg`` of the boundary between the two).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from signnav.geometry import heading_vector, wrap_angle
from signnav.navigation.grid import NavGrid
from signnav.scenes.semantics import DecisionPoint, Scene, SignFace
from signnav.signage.arrows import approach_of, arrow_class, entry_index, path_turn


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
    faces_by_point: dict[tuple[int, int], list[SignFace]] = {}
    for face in scene.sign_faces:
        if face.decision_point is not None:
            faces_by_point.setdefault((face.decision_point, face.approach), []).append(face)
    for point in scene.decision_points:
        if not point.has_choice:
            continue
        centre = np.asarray(point.position)
        entry = entry_index(path, centre, point.radius, grid)
        if entry is None or entry == 0:
            continue
        report.choices += 1
        branch = approach_of(path, entry, centre, point.approaches, point.radius)
        problem = "no clear approach" if branch is None else None
        if branch is not None:
            problem = _check_faces(
                grid, path[: entry + 1], place, point, branch,
                faces_by_point.get((point.index, branch), []),
                path_turn(path, centre, point.radius, point.approaches[branch] + math.pi, grid=grid),
                reading_distance, facing_deg, tolerance_deg,
            )
        if problem is None:
            report.covered += 1
        else:
            report.failures.append({"decision_point": point.index, "place": place, "problem": problem})
    return report


def _check_faces(
    grid: NavGrid, before: np.ndarray, place: str, point: DecisionPoint, branch: int, faces: list[SignFace],
    turn: float, reading_distance: float, facing_deg: float, tolerance_deg: float,
) -> str | None:
    """None if some face covers the choice, else why not."""
    if not faces:
        return "no face on this approach"
    wanted = _acceptable_arrows(turn, tolerance_deg)
    problem = "no face legible from the path"
    for face in faces:
        arrow = face.arrow_for(place)
        if arrow not in wanted:
            problem = f"face {face.index} shows {arrow} but the path goes {arrow_class(turn)}"
            continue
        if _legible_from(grid, face, before, reading_distance, facing_deg):
            return None
    return problem


def _legible_from(grid: NavGrid, face: SignFace, points: np.ndarray, reading_distance: float, facing_deg: float):
    centre = np.asarray(face.center[:2])
    offset = points - centre
    distance = np.linalg.norm(offset, axis=1)
    normal = heading_vector(face.normal_heading)
    cos_facing = (offset @ normal) / np.maximum(distance, 1e-9)
    candidates = points[(distance <= reading_distance) & (cos_facing >= math.cos(math.radians(facing_deg)))]
    if len(candidates) == 0:
        return False
    # Sight is checked to a point just in front of the face, so that a wall-mounted face is not hidden by its wall.
    target = centre + 0.1 * normal
    return bool(grid.line_of_sight(candidates, np.repeat(target[None], len(candidates), axis=0)).any())


def _acceptable_arrows(turn: float, tolerance_deg: float) -> set[str]:
    tol = math.radians(tolerance_deg)
    return {arrow_class(turn), arrow_class(float(wrap_angle(turn + tol))), arrow_class(float(wrap_angle(turn - tol)))}
