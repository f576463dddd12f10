"""Decision points found from the geometry: junctions, corners and halls, from the medial axis of the floor.

The medial axis (skeleton) of the space an agent's centre can reach, walls only (furniture does not change
which way a corridor goes), is turned into a graph of junctions, ends and branches. Spurs that run into the
corners of a room or hall are pruned, junctions whose inscribed circles overlap are merged (a wide crossing,
a hall), and each remaining junction of three or more branches is a decision point. A junction in a space
much wider than a corridor is a hall: its faces stand where each branch enters it. A node of two branches
that turn sharply is a corner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import networkx as nx
import numpy as np
from scipy import ndimage
from skimage.morphology import skeletonize

from signnav.geometry import heading_of, round_heading, wrap_angle
from signnav.navigation.grid import NavGrid, largest_component
from signnav.scenes.semantics import DecisionPoint

# A decision area reaches this many times the clearance at its centre, so that paths that cut the inner
# corner of a junction still pass through it.
RADIUS_FACTOR = 1.3
# A branch heading this close (degrees) to an opening seen from the centre is corrected to it.
OPENING_SNAP_DEG = 35.0
# Consecutive pixels of a medial-axis branch are at most a diagonal step apart; a longer jump ends a chain.
MAX_CHAIN_GAP_M = 0.5
# Two neighbouring clusters closer than this fraction of their summed decision radii are one decision point.
OVERLAP_TO_JOIN = 0.6
# A joined decision point spans at most this many times the largest clearance of its parts.
MAX_JOIN_WIDTH = 2.5


@dataclass(frozen=True)
class DecisionPointConfig:
    """How decision points are found.

    Attributes:
        skeleton_resolution: cell size (m) of the grid the medial axis is computed on.
        spur_factor: leaf branches shorter than spur_factor * clearance at their junction
            (+ 0.5 m) are pruned.
        hall_clearance: a junction whose clearance exceeds this (m) is a hall.
        corner_turn_deg: two-branch nodes turning more than this are corners.
        approach_distance: how far (m) beyond the decision area a branch is followed to find its heading.
    """

    skeleton_resolution: float = 0.1
    spur_factor: float = 2.0
    hall_clearance: float = 3.0
    corner_turn_deg: float = 55.0
    approach_distance: float = 1.5

    def __post_init__(self) -> None:
        if not 0.01 <= self.skeleton_resolution <= 0.5:
            raise ValueError(
                "DecisionPointConfig.skeleton_resolution must be in [0.01, 0.5] m, "
                f"got {self.skeleton_resolution}"
            )
        if self.spur_factor < 0:
            raise ValueError(f"DecisionPointConfig.spur_factor must be >= 0, got {self.spur_factor}")
        if self.hall_clearance <= 0:
            raise ValueError(
                f"DecisionPointConfig.hall_clearance must be positive, got {self.hall_clearance}"
            )
        if not 0.0 < self.corner_turn_deg < 180.0:
            raise ValueError(
                f"DecisionPointConfig.corner_turn_deg must be in (0, 180), got {self.corner_turn_deg}"
            )
        if self.approach_distance <= 0:
            raise ValueError(
                f"DecisionPointConfig.approach_distance must be positive, got {self.approach_distance}"
            )


def find_decision_points(
    grid: NavGrid, config: DecisionPointConfig | None = None
) -> tuple[DecisionPoint, ...]:
    """Junctions, corners and halls of the floor in ``grid``, ordered by position (x, then y)."""
    config = config or DecisionPointConfig()
    skeleton, clearance, res, origin = _skeleton(grid, config.skeleton_resolution)
    graph = _skeleton_graph(skeleton, clearance, res, origin)
    _prune_spurs(graph, config.spur_factor)
    clusters = _join_overlapping(graph, _merge_junctions(graph))
    points = []
    for members in clusters:
        point = _decision_point(graph, members, config)
        if point is not None:
            points.append(point)
    points.extend(_branch_corners(graph, config))
    points = [_refine_with_openings(grid, p) for p in points]
    points.sort(key=lambda p: (round(p[1][0], 2), round(p[1][1], 2)))
    return tuple(
        DecisionPoint(i, kind, (round(pos[0], 3), round(pos[1], 3)), round(radius, 3), approaches)
        for i, (kind, pos, radius, approaches) in enumerate(points)
    )


def _skeleton(grid: NavGrid, resolution: float) -> tuple[np.ndarray, np.ndarray, float, tuple[float, float]]:
    """Medial axis of the walls-only reachable space, on a coarser grid; clearance in metres on that grid."""
    factor = max(1, int(round(resolution / grid.resolution)))
    floor = grid.floor
    rows, cols = (floor.shape[0] // factor) * factor, (floor.shape[1] // factor) * factor
    coarse = floor[:rows, :cols].reshape(rows // factor, factor, cols // factor, factor).all(axis=(1, 3))
    res = grid.resolution * factor
    clearance = ndimage.distance_transform_edt(coarse) * res
    reach = largest_component(clearance >= grid.agent_radius + 0.5 * res)
    skeleton = skeletonize(reach)
    return skeleton, clearance, res, grid.origin


def _skeleton_graph(skeleton: np.ndarray, clearance: np.ndarray, res: float, origin) -> nx.MultiGraph:
    """Nodes: junction pixel clusters and end pixels; edges: the branches between them, with their pixels."""
    neighbours = ndimage.convolve(skeleton.astype(np.int32), np.ones((3, 3), np.int32), mode="constant") - 1
    neighbours[~skeleton] = 0
    node_mask = skeleton & (neighbours != 2)
    node_labels, node_count = ndimage.label(node_mask, structure=np.ones((3, 3)))
    branch_labels, branch_count = ndimage.label(skeleton & ~node_mask, structure=np.ones((3, 3)))

    def to_world(cells: np.ndarray) -> np.ndarray:
        return np.column_stack([origin[0] + (cells[:, 1] + 0.5) * res, origin[1] + (cells[:, 0] + 0.5) * res])

    graph = nx.MultiGraph()
    node_cells = ndimage.find_objects(node_labels)
    for label in range(1, node_count + 1):
        cells = np.argwhere(node_labels[node_cells[label - 1]] == label) + [
            s.start for s in node_cells[label - 1]
        ]
        centre = cells[np.argmax(clearance[cells[:, 0], cells[:, 1]])]
        graph.add_node(label, xy=to_world(centre[None])[0], clearance=float(clearance[tuple(centre)]))
    grown = ndimage.grey_dilation(node_labels, size=(3, 3))
    for label, window in enumerate(ndimage.find_objects(branch_labels), start=1):
        cells = np.argwhere(branch_labels[window] == label) + [s.start for s in window]
        ends = sorted(set(grown[cells[:, 0], cells[:, 1]].tolist()) - {0})
        xy = to_world(cells)
        clear = clearance[cells[:, 0], cells[:, 1]]
        length = len(cells) * res * 1.12  # diagonal steps are longer than a cell
        if len(ends) == 2:
            graph.add_edge(ends[0], ends[1], xy=xy, clear=clear, length=length)
        elif len(ends) == 1:  # a loop that leaves and comes back to one node
            graph.add_edge(ends[0], ends[0], xy=xy, clear=clear, length=length)
    return graph


def _prune_spurs(graph: nx.MultiGraph, spur_factor: float) -> None:
    """Remove short dead-end branches (into corners) until none is left; merge nodes left
    with two branches."""
    changed = True
    while changed:
        changed = False
        for node in list(graph.nodes):
            if not graph.has_node(node) or graph.degree(node) != 1:
                continue
            ((_, other, key),) = graph.edges(node, keys=True)
            if graph.degree(other) < 3:
                continue
            length = graph.edges[node, other, key]["length"]
            if length < spur_factor * graph.nodes[other]["clearance"] + 0.5:
                graph.remove_node(node)
                changed = True
    for node in [n for n in graph.nodes if graph.degree(n) == 0]:
        graph.remove_node(node)


def _merge_junctions(graph: nx.MultiGraph) -> list[list[int]]:
    """Clusters of nodes (degree >= 2): the node of most clearance takes the nodes within its inscribed circle
    (a wide crossing skeletonises into several junctions close together), then the next, and so on. A cluster
    never reaches beyond its centre's circle, so a long concourse gives a row of decision points, not one."""
    nodes = sorted(
        (n for n in graph.nodes if graph.degree(n) >= 2), key=lambda n: -graph.nodes[n]["clearance"]
    )
    owner: dict[int, int] = {}
    clusters: list[list[int]] = []
    for centre in nodes:
        if centre in owner:
            continue
        reach = graph.nodes[centre]["clearance"]
        xy = graph.nodes[centre]["xy"]
        members, frontier = [centre], [centre]
        owner[centre] = centre
        while frontier:  # grow along skeleton branches, inside the circle only
            node = frontier.pop()
            for other in graph.neighbors(node):
                if other in owner or graph.degree(other) < 2:
                    continue
                if np.linalg.norm(graph.nodes[other]["xy"] - xy) <= reach:
                    owner[other] = centre
                    members.append(other)
                    frontier.append(other)
        clusters.append(sorted(members))
    return clusters


def _join_overlapping(graph: nx.MultiGraph, clusters: list[list[int]]) -> list[list[int]]:
    """Join pairs of neighbouring clusters whose decision areas mostly overlap (two junctions of an offset
    crossing, the two ends of a hall's medial axis): one choice, not two. Each cluster joins at most once."""
    owner = {n: i for i, members in enumerate(clusters) for n in members}
    centres = [graph.nodes[max(m, key=lambda n: graph.nodes[n]["clearance"])] for m in clusters]
    neighbours = {
        tuple(sorted((owner[a], owner[b])))
        for a, b in graph.edges()
        if a in owner and b in owner and owner[a] != owner[b]
    }
    candidates = []
    for i, j in neighbours:
        distance = float(np.linalg.norm(centres[i]["xy"] - centres[j]["xy"]))
        reach = RADIUS_FACTOR * (centres[i]["clearance"] + centres[j]["clearance"])
        if distance < OVERLAP_TO_JOIN * reach:
            candidates.append((distance, i, j))
    # Union-find, refusing a join that would make a group wider than a few clearances (no
    # chains along a concourse).
    group = list(range(len(clusters)))
    spots: dict[int, list[dict]] = {i: [centres[i]] for i in range(len(clusters))}

    def find(i: int) -> int:
        while group[i] != i:
            i = group[i]
        return i

    for _, i, j in sorted(candidates):
        a, b = find(i), find(j)
        if a == b:
            continue
        merged = spots[a] + spots[b]
        width = max(float(np.linalg.norm(p["xy"] - q["xy"])) for p in merged for q in merged)
        if width > MAX_JOIN_WIDTH * max(p["clearance"] for p in merged):
            continue
        group[b] = a
        spots[a] = merged
    out: dict[int, list[int]] = {}
    for i, members in enumerate(clusters):
        out.setdefault(find(i), []).extend(members)
    return [sorted(m) for m in out.values()]


def _decision_point(graph: nx.MultiGraph, members: list[int], config: DecisionPointConfig):
    """(kind, position, radius, approach headings) of one cluster, or None if it is no decision point."""
    inside = set(members)
    best = max(members, key=lambda n: graph.nodes[n]["clearance"])
    clearance = graph.nodes[best]["clearance"]
    xy = np.array([graph.nodes[n]["xy"] for n in members])
    weights = np.array([graph.nodes[n]["clearance"] for n in members])
    centre = (xy * weights[:, None]).sum(axis=0) / weights.sum()
    spread = max(float(np.linalg.norm(p - centre)) + c for p, c in zip(xy, weights, strict=True))
    radius = max(RADIUS_FACTOR * clearance, spread if len(members) > 1 else 0.0, 0.8)
    headings = []
    for a, b, data in graph.edges(members, data=True):
        if a in inside and b in inside and a != b:
            continue
        headings.extend(_branch_headings(data["xy"], centre, radius + config.approach_distance, a == b))
    headings = _distinct(headings)
    if len(headings) >= 3:
        kind = "hall_entrance" if clearance >= config.hall_clearance else "junction"
    elif len(headings) == 2 and clearance < config.hall_clearance and not _has_short_leaf(graph, members):
        turn = math.pi - abs(float(wrap_angle(headings[0] - headings[1])))
        if math.degrees(turn) < config.corner_turn_deg:
            return None
        kind = "corner"
    else:
        return None
    return (
        kind,
        (float(centre[0]), float(centre[1])),
        float(radius),
        tuple(round_heading(h) for h in headings),
    )


def _refine_with_openings(grid: NavGrid, point: tuple) -> tuple:
    """Correct a junction's or corner's approach headings with the openings seen from its centre.

    The medial axis can bend near a junction, so that a branch's heading is off, or a branch can join the
    axis just outside the cluster and be missed. Rays cast from the centre over the walls-only floor show
    the ways out directly: each run of directions in which the floor goes on past the area is one. A branch
    heading within ``OPENING_SNAP_DEG`` of an opening takes the opening's heading; an opening with no branch
    near it is added. Halls (open all round) keep their branches.
    """
    kind, centre, radius, headings = point
    if kind == "hall_entrance":
        return point
    openings = _openings(grid, np.asarray(centre), radius)
    if not openings:
        return point
    out = list(headings)
    for opening in openings:
        gaps = [abs(float(wrap_angle(opening - h))) for h in out]
        best = int(np.argmin(gaps)) if gaps else -1
        if best >= 0 and gaps[best] <= math.radians(OPENING_SNAP_DEG):
            out[best] = opening
        else:
            out.append(opening)
    out = _distinct(out)
    if kind == "corner" and len(out) >= 3:
        kind = "junction"
    return kind, centre, radius, tuple(round_heading(h) for h in out)


def _openings(grid: NavGrid, centre: np.ndarray, radius: float, step_deg: float = 3.0) -> list[float]:
    """Headings of the runs of directions in which the floor reaches 1 m past a decision area's edge."""
    angles = np.radians(np.arange(0.0, 360.0, step_deg))
    steps = np.arange(0.0, radius + 1.0, 0.5 * grid.resolution)
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    points = centre + steps[None, :, None] * directions[:, None, :]
    open_ = grid.sample(grid.floor, points, outside=False).all(axis=1)
    if open_.all() or not open_.any():
        return []
    shift = int(np.argmin(open_))  # start the circle on a closed direction
    open_, angles = np.roll(open_, -shift), np.roll(angles, -shift)
    runs, start = [], None
    for i, is_open in enumerate([*open_, False]):
        if is_open and start is None:
            start = i
        elif not is_open and start is not None:
            runs.append(angles[start:i])
            start = None
    return [float(np.arctan2(np.sin(r).mean(), np.cos(r).mean())) for r in runs if len(r) >= 2]


def _has_short_leaf(graph: nx.MultiGraph, members: list[int], min_length: float = 3.0) -> bool:
    """True if a branch of the cluster ends nearby in a dead end (a room's inside, not a way on)."""
    for a, b, data in graph.edges(members, data=True):
        far = b if a in members else a
        if graph.degree(far) == 1 and data["length"] < min_length:
            return True
    return False


def _branch_corners(graph: nx.MultiGraph, config: DecisionPointConfig) -> list:
    """Sharp turns inside long corridor branches (an L-shaped corridor has no junction at its corner)."""
    found = []
    window = 1.5
    for a, b, data in graph.edges(data=True):
        if data["length"] < 2 * window + 1.0 or a == b:
            continue
        chain, clear = _order_chain(data["xy"], data["clear"], graph.nodes[a]["xy"])
        steps = np.linalg.norm(np.diff(chain, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(steps)])
        lo, hi = np.searchsorted(arc, arc - window), np.searchsorted(arc, arc + window)
        hi = np.minimum(hi, len(chain) - 1)
        valid = (arc >= window + 0.5) & (arc <= arc[-1] - window - 0.5)
        back, ahead = chain - chain[lo], chain[hi] - chain
        turn = np.abs(wrap_angle(np.arctan2(ahead[:, 1], ahead[:, 0]) - np.arctan2(back[:, 1], back[:, 0])))
        turn[~valid] = 0.0
        while turn.max(initial=0.0) > math.radians(config.corner_turn_deg):
            i = int(np.argmax(turn))
            centre = chain[i]
            radius = max(0.8, RADIUS_FACTOR * float(clear[i]))
            headings = [
                _branch_headings(chain[: i + 1], centre, radius + config.approach_distance, False)[0],
                _branch_headings(chain[i:], centre, radius + config.approach_distance, False)[0],
            ]
            found.append(
                (
                    "corner",
                    (float(centre[0]), float(centre[1])),
                    radius,
                    tuple(round_heading(h) for h in headings),
                )
            )
            turn[np.abs(arc - arc[i]) < 2 * window] = 0.0
    return found


def _order_chain(xy: np.ndarray, clear: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Order the pixels of one branch into a chain, walking from the end nearest ``start`` to the nearest
    unvisited pixel each step; a jump longer than ``MAX_CHAIN_GAP_M`` ends the walk."""
    current = int(np.argmin(np.linalg.norm(xy - start, axis=1)))
    order = [current]
    used = np.zeros(len(xy), dtype=bool)
    used[current] = True
    for _ in range(len(xy) - 1):
        d = np.linalg.norm(xy - xy[current], axis=1)
        d[used] = np.inf
        nxt = int(np.argmin(d))
        if d[nxt] > MAX_CHAIN_GAP_M:
            break
        used[nxt] = True
        order.append(nxt)
        current = nxt
    return xy[order], clear[order]


def _branch_headings(xy: np.ndarray, centre: np.ndarray, reach: float, loop: bool) -> list[float]:
    """Heading from the centre to where the branch crosses the circle of radius ``reach``
    (both ends if a loop)."""
    d = np.linalg.norm(xy - centre, axis=1)
    ring = np.abs(d - reach) < 0.35
    if not ring.any():  # a branch shorter than the reach: aim at its far end
        ring = d >= d.max() - 0.2
    points = xy[ring]
    if not loop:
        mean = points.mean(axis=0) - centre
        return [heading_of(mean)]
    # A loop leaves and comes back: cluster its ring points into two directions.
    angles = np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0])
    first = angles[0]
    near = np.abs(wrap_angle(angles - first)) < 0.5
    out = [heading_of(np.mean(points[near] - centre, axis=0))]
    if (~near).any():
        out.append(heading_of(np.mean(points[~near] - centre, axis=0)))
    return out


def _distinct(headings: list[float], min_separation: float = math.radians(25.0)) -> list[float]:
    """Headings with near-duplicates removed (two branches leaving the same way are one way out)."""
    out: list[float] = []
    for h in sorted(headings):
        if all(abs(float(wrap_angle(h - o))) >= min_separation for o in out):
            out.append(float(h))
    return out
