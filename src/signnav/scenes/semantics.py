"""What a scene knows besides its mesh: decision points and sign faces, and the Scene that holds them all.

These are data only; :mod:`signnav.signage` decides where decision points and signs are and what arrows they
show, and :mod:`signnav.scenes.mesh` turns a Scene into triangles.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from signnav.scenes.floorplan import FloorPlan

ARROW_CLASSES: tuple[str, ...] = (
    "straight",
    "left",
    "right",
    "straight_left",
    "straight_right",
    "back",
    "arrival",
)
DECISION_KINDS: tuple[str, ...] = ("junction", "corner", "hall_entrance")
MOUNTS: tuple[str, ...] = ("hanging", "wall")


@dataclass(frozen=True)
class DecisionPoint:
    """A place where a walker must choose: a junction, a corner, the entrance of a hall.

    Attributes:
        index: position in ``Scene.decision_points``.
        kind: one of ``DECISION_KINDS``.
        position: centre (x, y), metres.
        radius: extent of the decision area around the centre, metres (paths within it pass the point).
        approaches: headings (radians) of the ways out of the decision point, one per branch: a walker who
            arrives by branch i comes in along heading ``approaches[i] + pi``.
    """

    index: int
    kind: str
    position: tuple[float, float]
    radius: float
    approaches: tuple[float, ...]

    @property
    def has_choice(self) -> bool:
        """True where a walker arriving by one branch can leave by two or more others."""
        return len(self.approaches) >= 3


@dataclass(frozen=True)
class SignRow:
    """One row of a sign face: an arrow glyph and the places it serves."""

    arrow: str
    places: tuple[str, ...]

    def __post_init__(self) -> None:
        if self.arrow not in ARROW_CLASSES:
            raise ValueError(f"SignRow.arrow must be one of {ARROW_CLASSES}, got {self.arrow!r}")


@dataclass(frozen=True)
class SignFace:
    """One readable side of a sign: a vertical rectangle turned towards one approach.

    Attributes:
        index: position in ``Scene.sign_faces``.
        decision_point: index of the decision point it serves, or None for an arrival mark.
        approach: index of the approach branch (into ``DecisionPoint.approaches``) it is turned to, or None.
        mount: "hanging" (from the ceiling) or "wall" (on a wall).
        center: (x, y, z) of the face's centre, metres.
        normal_heading: heading of the face's normal, from the face towards its readers, radians.
        width: metres.
        height: metres.
        rows: what it shows, top row first.
    """

    index: int
    decision_point: int | None
    approach: int | None
    mount: str
    center: tuple[float, float, float]
    normal_heading: float
    width: float
    height: float
    rows: tuple[SignRow, ...]

    def arrow_for(self, place: str) -> str | None:
        """The arrow class this face shows for ``place``, or None if no row serves it."""
        for row in self.rows:
            if place in row.places:
                return row.arrow
        return None


@dataclass(frozen=True)
class Scene:
    """A building ready to navigate: its floor plan, decision points and signs.

    Attributes:
        plan: the floor plan.
        decision_points: junctions, corners and hall entrances found from the geometry.
        sign_faces: every sign face; the same signs serve every episode.
        agent_radius: radius (m) of the agent that the signage and reference paths were made for.
        metadata: facts about how it was made (JSON-serialisable).
    """

    plan: FloorPlan
    decision_points: tuple[DecisionPoint, ...] = ()
    sign_faces: tuple[SignFace, ...] = ()
    agent_radius: float = 0.2
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def scene_id(self) -> str:
        return self.plan.name

    def to_dict(self) -> dict[str, Any]:
        return {
            "scene_id": self.scene_id,
            "plan": self.plan.to_dict(),
            "decision_points": [
                {
                    "index": d.index,
                    "kind": d.kind,
                    "position": [round(v, 3) for v in d.position],
                    "radius": round(d.radius, 3),
                    "approaches": [round(a, 4) for a in d.approaches],
                }
                for d in self.decision_points
            ],
            "sign_faces": [
                {
                    "index": f.index,
                    "decision_point": f.decision_point,
                    "approach": f.approach,
                    "mount": f.mount,
                    "center": [round(v, 3) for v in f.center],
                    "normal_heading": round(f.normal_heading, 4),
                    "width": round(f.width, 3),
                    "height": round(f.height, 3),
                    "rows": [{"arrow": r.arrow, "places": list(r.places)} for r in f.rows],
                }
                for f in self.sign_faces
            ],
            "agent_radius": self.agent_radius,
            "metadata": self.metadata,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scene:
        return cls(
            plan=FloorPlan.from_dict(data["plan"]),
            decision_points=tuple(
                DecisionPoint(
                    int(d["index"]),
                    d["kind"],
                    tuple(d["position"]),
                    float(d["radius"]),
                    tuple(d["approaches"]),
                )
                for d in data.get("decision_points", [])
            ),
            sign_faces=tuple(
                SignFace(
                    index=int(f["index"]),
                    decision_point=f["decision_point"],
                    approach=f["approach"],
                    mount=f["mount"],
                    center=tuple(f["center"]),
                    normal_heading=float(f["normal_heading"]),
                    width=float(f["width"]),
                    height=float(f["height"]),
                    rows=tuple(SignRow(r["arrow"], tuple(r["places"])) for r in f["rows"]),
                )
                for f in data.get("sign_faces", [])
            ),
            agent_radius=float(data.get("agent_radius", 0.2)),
            metadata=dict(data.get("metadata", {})),
        )
