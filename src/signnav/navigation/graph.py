"""The Poisson-disk waypoint graph: nodes spread over the navigable space, each kept where
clearance is largest.

Nodes are a maximal set of navigable points no two closer than ``spacing`` (a Poisson-disk sample), chosen
greedily in order of decreasing clearance so that they sit on the middle lines of corridors and doorways.
Edges join nodes within ``connect_radius`` whose straight segment stays navigable. Shortest paths are Dijkstra
on the sparse graph (scipy).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial import cKDTree
from skimage.morphology import skeletonize

from signnav.navigation.grid import NavGrid


@dataclass(frozen=True)
class GraphConfig:
    """How the waypoint graph is made.

    Attributes:
        spacing: the smallest distance between two nodes, metres.
        connect_radius: nodes closer than this are joined when the segment between them is navigable, metres.
        candidate_stride: candidates are taken from every n-th grid cell (1 = all cells; 2 is 4x fewer).
        min_wall_gap: off the medial axis, a node keeps 2 * agent_radius + this (m) from walls.
    """

    spacing: float = 1.0
    connect_radius: float = 2.4
    candidate_stride: int = 2
    min_wall_gap: float = 0.1

    def __post_init__(self) -> None:
        if not 0.2 <= self.spacing <= 5.0:
            raise ValueError(f"GraphConfig.spacing must be in [0.2, 5] m, got {self.spacing}")
        if self.connect_radius <= self.spacing:
            raise ValueError(
                f"GraphConfig.connect_radius must exceed spacing ({self.spacing}), got {self.connect_radius}"
            )
        if self.candidate_stride < 1:
            raise ValueError(f"GraphConfig.candidate_stride must be >= 1, got {self.candidate_stride}")


@dataclass(frozen=True)
class WaypointGraph:
    """Nodes (N, 2) in metres, their clearance (N,), undirected edges (E, 2) and edge lengths (E,)."""

    nodes: np.ndarray
    clearance: np.ndarray
    edges: np.ndarray
    lengths: np.ndarray

    @cached_property
    def matrix(self) -> sparse.csr_matrix:
        """Symmetric sparse adjacency matrix weighted by edge length."""
        n = len(self.nodes)
        i, j = self.edges[:, 0], self.edges[:, 1]
        return sparse.coo_matrix(
            (np.concatenate([self.lengths, self.lengths]), (np.concatenate([i, j]), np.concatenate([j, i]))),
            shape=(n, n),
        ).tocsr()

    @cached_property
    def tree(self) -> cKDTree:
        return cKDTree(self.nodes)

    def degree(self) -> np.ndarray:
        return np.bincount(self.edges.ravel(), minlength=len(self.nodes))

    def component_count(self) -> int:
        return int(csgraph.connected_components(self.matrix, directed=False)[0])


def build_waypoint_graph(
    grid: NavGrid, config: GraphConfig | None, rng: np.random.Generator
) -> WaypointGraph:
    """Poisson-disk sample the navigable space, keeping the points of most clearance, and connect them."""
    config = config or GraphConfig()
    candidates, priority = _candidates(grid, config, rng)
    nodes = _greedy_poisson_disk(candidates, priority, config.spacing)
    graph = _connect(grid, nodes, config.connect_radius)
    return _keep_main_component(graph)


def _candidates(
    grid: NavGrid, config: GraphConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Candidate points and their priority: medial-axis cells first (they run through doorways),
    then the rest."""
    stride = config.candidate_stride
    mask = np.zeros_like(grid.navigable)
    # Off the medial axis, nodes keep away from walls: no candidate with less than the agent's
    # radius to spare.
    roomy = grid.navigable & (grid.clearance >= 2.0 * grid.agent_radius + config.min_wall_gap)
    mask[::stride, ::stride] = roomy[::stride, ::stride]
    skeleton = skeletonize(grid.navigable)
    cells = np.argwhere(mask | skeleton)
    clearance = grid.clearance[cells[:, 0], cells[:, 1]].astype(np.float64)
    on_axis = skeleton[cells[:, 0], cells[:, 1]]
    # Ties are broken by the generator so that equal-clearance halls do not fill in raster order.
    priority = clearance + 100.0 * on_axis + 1e-3 * grid.resolution * rng.random(len(cells))
    return grid.to_world(cells), priority


def _greedy_poisson_disk(points: np.ndarray, priority: np.ndarray, spacing: float) -> np.ndarray:
    """Accept points in order of decreasing priority when no accepted point is closer than ``spacing``."""
    order = np.argsort(-priority, kind="stable")
    cell = spacing / np.sqrt(2.0)  # at most one accepted point per hash cell
    origin = points.min(axis=0)
    keys = np.floor((points - origin) / cell).astype(np.int64) + 2
    occupant = np.full(tuple(keys.max(axis=0) + 3), -1, dtype=np.int64)
    accepted = _accept_spaced(points, order, keys, occupant, spacing * spacing)
    return points[np.flatnonzero(accepted)]


@numba.njit(cache=True)
def _accept_spaced(points, order, keys, occupant, spacing2) -> np.ndarray:
    """The greedy pass of :func:`_greedy_poisson_disk`, compiled: which points are accepted."""
    accepted = np.zeros(points.shape[0], dtype=np.bool_)
    for idx in order:
        kx, ky = keys[idx, 0], keys[idx, 1]
        free = True
        for a in range(kx - 2, kx + 3):
            for b in range(ky - 2, ky + 3):
                other = occupant[a, b]
                if other >= 0:
                    dx = points[other, 0] - points[idx, 0]
                    dy = points[other, 1] - points[idx, 1]
                    if dx * dx + dy * dy < spacing2:
                        free = False
        if free:
            occupant[kx, ky] = idx
            accepted[idx] = True
    return accepted


def _connect(grid: NavGrid, nodes: np.ndarray, radius: float) -> WaypointGraph:
    pairs = np.array(sorted(cKDTree(nodes).query_pairs(radius)), dtype=np.int64).reshape(-1, 2)
    ok = np.zeros(len(pairs), dtype=bool)
    for start in range(0, len(pairs), 4096):  # bounded memory on big buildings
        chunk = pairs[start : start + 4096]
        ok[start : start + 4096] = grid.segments_clear(nodes[chunk[:, 0]], nodes[chunk[:, 1]])
    edges = pairs[ok]
    lengths = np.linalg.norm(nodes[edges[:, 0]] - nodes[edges[:, 1]], axis=1)
    return WaypointGraph(nodes, grid.clearance_at(nodes), edges, lengths)


def _keep_main_component(graph: WaypointGraph) -> WaypointGraph:
    count, labels = csgraph.connected_components(graph.matrix, directed=False)
    if count <= 1:
        return graph
    main = np.argmax(np.bincount(labels))
    keep = labels == main
    remap = np.cumsum(keep) - 1
    edge_keep = keep[graph.edges[:, 0]] & keep[graph.edges[:, 1]]
    return WaypointGraph(
        graph.nodes[keep], graph.clearance[keep], remap[graph.edges[edge_keep]], graph.lengths[edge_keep]
    )
