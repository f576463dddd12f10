"""Signage coverage on the small building: every choice on every reference path is signed, and gaps show."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from signnav.episodes.sampling import EpisodeSampler, EpisodeSamplingConfig
from signnav.scenes.semantics import SignRow
from signnav.signage.coverage import CoverageReport, path_coverage
from signnav.signage.placement import approach_start
from signnav.signage.world import World


@pytest.fixture(scope="module")
def episodes(small_building_world: World):
    world = small_building_world
    sampler = EpisodeSampler(world.scene.scene_id, world.scene.plan.places, world.grid, world.planner)
    return sampler.sample(100, EpisodeSamplingConfig(), np.random.default_rng(0))


def _coverage(scene, world: World, episodes) -> CoverageReport:
    report = CoverageReport()
    for episode in episodes:
        report.add(path_coverage(scene, world.grid, episode.reference_path, episode.goal.place), keep=1000)
    return report


def _busiest_choice(world: World, episodes) -> int:
    """Index of the decision point with a choice that most reference paths pass (all are unsigned there)."""
    unsigned = _coverage(replace(world.scene, sign_faces=()), world, episodes)
    assert unsigned.covered == 0 and len(unsigned.failures) == unsigned.choices
    points = [f["decision_point"] for f in unsigned.failures]
    return max(set(points), key=points.count)


def test_every_choice_on_the_reference_paths_is_signed(small_building_world, episodes) -> None:
    report = _coverage(small_building_world.scene, small_building_world, episodes)
    # The building has four junctions; 100 paths pass them many times.
    assert report.choices >= 40
    assert report.ratio == 1.0, report.failures[:5]
    assert report.failures == []


def test_removing_a_decision_points_faces_shows_in_the_coverage(small_building_world, episodes) -> None:
    world = small_building_world
    busiest = _busiest_choice(world, episodes)
    faces = tuple(f for f in world.scene.sign_faces if f.decision_point != busiest)
    assert len(faces) < len(world.scene.sign_faces)
    report = _coverage(replace(world.scene, sign_faces=faces), world, episodes)
    assert report.ratio < 1.0
    assert report.choices - report.covered == len(report.failures)
    assert {f["decision_point"] for f in report.failures} == {busiest}
    assert {f["problem"] for f in report.failures} == {"no face legible from the path"}


def _path_through(world: World, point, branch: int, place: str) -> np.ndarray:
    start = approach_start(world.grid, point, point.approaches[branch], point.radius + 4.0)
    return world.planner.reference_path(start, np.asarray(world.scene.plan.place(place).position))


def test_a_wrong_arrow_is_reported(small_building_world) -> None:
    world = small_building_world
    scene = world.scene
    # A face at a junction with rows for two ways (not "back"), and the places on its first row.
    face = next(
        f
        for f in scene.sign_faces
        if f.decision_point is not None
        and scene.decision_points[f.decision_point].has_choice
        and sum(r.arrow != "back" for r in f.rows) >= 2
    )
    point = scene.decision_points[face.decision_point]
    first, second = (r for r in face.rows if r.arrow != "back")
    place = first.places[0]
    path = _path_through(world, point, face.approach, place)
    assert path_coverage(scene, world.grid, path, place).ratio == 1.0

    swapped_rows = tuple(
        SignRow(second.arrow, r.places)
        if r is first
        else SignRow(first.arrow, r.places)
        if r is second
        else r
        for r in face.rows
    )
    swapped = replace(face, rows=swapped_rows)
    faces = tuple(swapped if f.index == face.index else f for f in scene.sign_faces)
    report = path_coverage(replace(scene, sign_faces=faces), world.grid, path, place)
    assert report.ratio < 1.0
    (failure,) = [f for f in report.failures if f["decision_point"] == point.index]
    assert failure["place"] == place
    assert f"face {face.index} shows {second.arrow}" in failure["problem"]
    assert first.arrow in failure["problem"]


def test_a_face_turned_away_is_not_legible(small_building_world) -> None:
    world = small_building_world
    scene = world.scene
    face = next(
        f
        for f in scene.sign_faces
        if f.decision_point is not None
        and f.mount == "hanging"
        and scene.decision_points[f.decision_point].has_choice
    )
    point = scene.decision_points[face.decision_point]
    place = face.rows[0].places[0]
    path = _path_through(world, point, face.approach, place)
    turned = replace(face, normal_heading=face.normal_heading + math.pi)
    # The turned face is the decision point's only face, so that no other face of it can show the way instead.
    faces = tuple(
        turned if f.index == face.index else f for f in scene.sign_faces if f.decision_point != point.index
    )
    faces = (*faces, turned)
    report = path_coverage(replace(scene, sign_faces=faces), world.grid, path, place)
    problems = [f["problem"] for f in report.failures if f["decision_point"] == point.index]
    assert problems == ["no face legible from the path"]


def test_a_path_that_starts_inside_a_decision_area_is_not_asked_about_it(small_building_world) -> None:
    world = small_building_world
    point = next(p for p in world.scene.decision_points if p.has_choice)
    start = np.asarray(point.position)
    place = world.scene.plan.places[0].name
    path = world.planner.reference_path(start, np.asarray(world.scene.plan.place(place).position))
    report = path_coverage(replace(world.scene, sign_faces=()), world.grid, path, place)
    assert point.index not in {f["decision_point"] for f in report.failures}


def test_coverage_report_adds_counts_and_keeps_a_few_failures() -> None:
    total = CoverageReport()
    assert total.ratio == 1.0  # no choices, nothing missed
    for _ in range(30):
        total.add(CoverageReport(choices=2, covered=1, failures=[{"decision_point": 0}]), keep=20)
    assert (total.choices, total.covered) == (60, 30)
    assert total.ratio == pytest.approx(0.5)
    assert len(total.failures) == 20


def test_a_path_that_only_brushes_the_area_is_not_asked_about_it(plus_world) -> None:
    # The plus crossing: its decision area is a disc about the centre. A path that dips into it from the west
    # arm and goes back out west does not pass the junction; one that goes on east does.
    world = plus_world
    (point,) = [p for p in world.scene.decision_points if p.has_choice]
    centre = np.asarray(point.position)
    west = centre + np.array([-6.0, 0.0])
    dip = centre + np.array([-0.8 * point.radius, 0.3])
    brushing = np.array([west, dip, west + np.array([0.0, 0.4])])
    through = np.array([west, centre, centre + np.array([6.0, 0.0])])
    place = world.scene.plan.places[0].name
    assert path_coverage(world.scene, world.grid, brushing, place).choices == 0
    assert path_coverage(world.scene, world.grid, through, place).choices == 1
