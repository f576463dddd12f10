"""Top-down pictures of a scene: walls, navigable area, waypoint graph, decision points, signs, places,
paths."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402

from signnav.fileio import atomic_write_bytes  # noqa: E402
from signnav.geometry import heading_vector  # noqa: E402

if TYPE_CHECKING:
    from collections.abc import Sequence

    from matplotlib.figure import Figure

    from signnav.episodes.format import Episode
    from signnav.signage.world import World

_ARROW_TURN = {
    "straight": 0.0,
    "straight_left": 45.0,
    "left": 90.0,
    "straight_right": -45.0,
    "right": -90.0,
    "back": 180.0,
}
_DP_COLOURS = {"junction": "#d62728", "corner": "#ff7f0e", "hall_entrance": "#9467bd"}


def save_topdown(
    world: World, path: str | Path, episodes: Sequence[Episode] = (), graph: bool = True, dpi: int = 110
) -> Path:
    """Draw ``world`` (a :class:`signnav.signage.world.World`) from above and save it as a PNG atomically."""
    fig = draw_topdown(world, episodes=episodes, graph=graph)
    path = Path(path)
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())
    return path


def draw_topdown(world: World, episodes: Sequence[Episode] = (), graph: bool = True) -> Figure:
    """A matplotlib Figure of the scene seen from above (x east, y north)."""
    scene, grid = world.scene, world.grid
    plan = scene.plan
    x0, y0, x1, y1 = plan.bounds
    scale = 12.0 / max(x1 - x0, y1 - y0)
    fig, ax = plt.subplots(figsize=(max(4.0, (x1 - x0) * scale + 1.0), max(4.0, (y1 - y0) * scale + 1.0)))
    ax.set_facecolor("#3a3a3a")
    extent = (
        grid.origin[0],
        grid.origin[0] + grid.shape[1] * grid.resolution,
        grid.origin[1],
        grid.origin[1] + grid.shape[0] * grid.resolution,
    )
    layer = np.zeros((*grid.shape, 4))
    layer[grid.floor] = (0.93, 0.93, 0.9, 1.0)
    layer[grid.navigable] = (0.78, 0.88, 0.78, 1.0)
    layer[grid.floor & ~grid.free] = (0.45, 0.4, 0.35, 1.0)
    ax.imshow(layer, origin="lower", extent=extent, interpolation="nearest")
    for poly in plan.free_space.geoms:
        for ring in [poly.exterior, *poly.interiors]:
            xy = np.asarray(ring.coords)
            ax.plot(xy[:, 0], xy[:, 1], color="black", lw=0.8)
    for obstacle in plan.obstacles:
        ax.add_patch(
            PolygonPatch(np.asarray(obstacle.polygon.exterior.coords), closed=True, fc="#6b5a48", ec="none")
        )
    for door in plan.closed_doors:
        d = heading_vector(door.heading + math.pi / 2) * 0.45
        p = np.asarray(door.position)
        ax.plot([p[0] - d[0], p[0] + d[0]], [p[1] - d[1], p[1] + d[1]], color="#8c564b", lw=2.0)
    if graph:
        segments = world.graph.nodes[world.graph.edges]
        ax.add_collection(LineCollection(segments, colors="#1f77b4", linewidths=0.25, alpha=0.5))
        ax.plot(world.graph.nodes[:, 0], world.graph.nodes[:, 1], ".", color="#1f77b4", ms=1.0, alpha=0.6)
    _draw_paths(ax, episodes)
    _draw_decision_points(ax, scene)
    _draw_signs(ax, scene)
    _draw_places(ax, plan)
    ax.set_xlim(x0 - 1, x1 + 1)
    ax.set_ylim(y0 - 1, y1 + 1)
    ax.set_aspect("equal")
    ax.set_title(
        f"{plan.name} ({plan.kind}): {plan.floor_area_m2:.0f} m2, {len(plan.places)} places, "
        f"{len(scene.decision_points)} decision points, {len(scene.sign_faces)} sign faces",
        fontsize=9,
    )
    ax.tick_params(labelsize=7)
    fig.tight_layout()
    return fig


def _draw_paths(ax, episodes) -> None:
    colours = plt.get_cmap("tab10")
    for i, episode in enumerate(episodes):
        path = np.asarray(episode.reference_path)
        ax.plot(path[:, 0], path[:, 1], color=colours(i % 10), lw=1.6, alpha=0.9)
        ax.plot(path[0, 0], path[0, 1], "o", color=colours(i % 10), ms=4)
        ax.plot(path[-1, 0], path[-1, 1], "*", color=colours(i % 10), ms=8)


def _draw_decision_points(ax, scene) -> None:
    for point in scene.decision_points:
        colour = _DP_COLOURS.get(point.kind, "red")
        ax.add_patch(plt.Circle(point.position, point.radius, fill=False, ec=colour, lw=0.8, ls="--"))
        ax.plot(*point.position, "o", color=colour, ms=3)


def _draw_signs(ax, scene) -> None:
    for face in scene.sign_faces:
        c = np.asarray(face.center[:2])
        along = heading_vector(face.normal_heading + math.pi / 2) * face.width / 2
        colour = "#0b6e4f" if face.mount == "hanging" else "#005a9c"
        ax.plot([c[0] - along[0], c[0] + along[0]], [c[1] - along[1], c[1] + along[1]], color=colour, lw=2.2)
        if face.rows[0].arrow == "arrival":
            ax.plot(*c, "s", color="#e377c2", ms=4)
            continue
        # One small arrow per row, drawn in the world as the reader would turn: reader faces -normal.
        reader = face.normal_heading + math.pi
        for k, row in enumerate(face.rows[:4]):
            h = reader + math.radians(_ARROW_TURN[row.arrow])
            base = c + heading_vector(face.normal_heading) * (0.25 + 0.35 * k)
            v = heading_vector(h) * 0.5
            ax.annotate("", xy=base + v, xytext=base, arrowprops=dict(arrowstyle="->", color=colour, lw=0.8))


def _draw_places(ax, plan) -> None:
    for place in plan.places:
        ax.plot(*place.position, "*", color="#e377c2", ms=6, mec="black", mew=0.3)
        ax.annotate(
            place.name, place.position, xytext=(3, 3), textcoords="offset points", fontsize=5.5, color="#222"
        )
