"""The Poisson-disk waypoint graph: connected, spread out, on navigable segments, on the
middle of corridors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from signnav.navigation.graph import GraphConfig, build_waypoint_graph
from signnav.navigation.grid import build_nav_grid

PLANS = ["plus_plan", "tee_plan", "ell_plan", "door_room_plan", "small_building_plan"]


@pytest.fixture(scope="module", params=PLANS)
def grid_and_graph(request):
    grid = build_nav_grid(request.getfixturevalue(request.param))
    return grid, build_waypoint_graph(grid, GraphConfig(), np.random.default_rng(0))


def test_the_graph_is_one_connected_component(grid_and_graph) -> None:
    _, graph = grid_and_graph
    assert len(graph.nodes) > 10
    assert graph.component_count() == 1
    assert (graph.degree() >= 1).all()


def test_no_two_nodes_are_closer_than_the_spacing(grid_and_graph) -> None:
    _, graph = grid_and_graph
    assert pdist(graph.nodes).min() >= GraphConfig().spacing - 1e-9


def test_nodes_cover_the_navigable_space(grid_and_graph) -> None:
    grid, graph = grid_and_graph
    # A maximal Poisson-disk set over the cells that keep away from walls: every navigable
    # cell is within about one spacing of a node, plus the strip along the walls where nodes
    # are not put (and two cells of stride).
    config = GraphConfig()
    xy = grid.to_world(np.argwhere(grid.navigable))
    distance, _ = graph.tree.query(xy)
    wall_strip = (grid.agent_radius + config.min_wall_gap) * np.sqrt(2.0)  # diagonally into a corner
    assert distance.max() <= config.spacing + wall_strip + 2 * grid.resolution


def test_every_edge_is_a_navigable_segment_shorter_than_the_connect_radius(grid_and_graph) -> None:
    grid, graph = grid_and_graph
    config = GraphConfig()
    a, b = graph.nodes[graph.edges[:, 0]], graph.nodes[graph.edges[:, 1]]
    assert grid.is_navigable(graph.nodes).all()
    assert grid.segments_clear(a, b).all()
    np.testing.assert_allclose(graph.lengths, np.linalg.norm(a - b, axis=1))
    assert (graph.lengths <= config.connect_radius).all()
    assert (graph.edges[:, 0] != graph.edges[:, 1]).all()
    # Each undirected edge once.
    assert len({tuple(sorted(e)) for e in graph.edges.tolist()}) == len(graph.edges)
    matrix = graph.matrix
    assert (matrix != matrix.T).nnz == 0


def test_the_middle_line_is_taken_first(straight_plan) -> None:
    grid = build_nav_grid(straight_plan)
    graph = build_waypoint_graph(grid, None, np.random.default_rng(0))
    spacing = GraphConfig().spacing
    # The medial axis of a 2.4 m corridor, y = 1.2, carries nodes all along, at most two spacings apart
    # (accepted in random order, a gap can be up to just under 2 spacings).
    middle = graph.nodes[np.abs(graph.nodes[:, 1] - 1.2) < 2 * grid.resolution]
    assert len(middle) >= (20 - 2 * 0.2) / (2 * spacing)
    xs = np.sort(middle[:, 0])
    assert np.diff(xs).max() < 2 * spacing
    assert xs[0] < 1.0 + spacing and xs[-1] > 19.0 - spacing
    np.testing.assert_allclose(graph.clearance, grid.clearance_at(graph.nodes), atol=1e-6)


def test_nodes_favour_clearance(grid_and_graph) -> None:
    grid, graph = grid_and_graph
    navigable_mean = float(grid.clearance[grid.navigable].mean())
    assert float(graph.clearance.mean()) > 1.1 * navigable_mean


def test_the_same_seed_gives_the_same_graph_and_another_seed_another(plus_plan) -> None:
    grid = build_nav_grid(plus_plan)
    first = build_waypoint_graph(grid, None, np.random.default_rng(7))
    again = build_waypoint_graph(grid, None, np.random.default_rng(7))
    other = build_waypoint_graph(grid, None, np.random.default_rng(8))
    np.testing.assert_array_equal(first.nodes, again.nodes)
    np.testing.assert_array_equal(first.edges, again.edges)
    assert first.nodes.shape != other.nodes.shape or not np.array_equal(first.nodes, other.nodes)


def test_a_finer_spacing_gives_more_nodes(plus_plan) -> None:
    grid = build_nav_grid(plus_plan)
    coarse = build_waypoint_graph(
        grid, GraphConfig(spacing=1.5, connect_radius=3.0), np.random.default_rng(0)
    )
    fine = build_waypoint_graph(grid, GraphConfig(spacing=0.5, connect_radius=1.2), np.random.default_rng(0))
    assert len(fine.nodes) > 2 * len(coarse.nodes)
    assert pdist(fine.nodes).min() >= 0.5 - 1e-9
    assert fine.component_count() == coarse.component_count() == 1


@pytest.mark.parametrize(
    ("fields", "name"),
    [
        ({"spacing": 0.1}, "spacing"),
        ({"spacing": 6.0, "connect_radius": 10.0}, "spacing"),
        ({"spacing": 1.0, "connect_radius": 1.0}, "connect_radius"),
        ({"candidate_stride": 0}, "candidate_stride"),
    ],
)
def test_config_errors_name_the_field(fields: dict, name: str) -> None:
    with pytest.raises(ValueError, match=f"GraphConfig.{name}"):
        GraphConfig(**fields)
