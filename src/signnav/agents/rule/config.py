"""The rule agent's configuration: what it assumes of its body and camera, and its thresholds."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class RuleAgentConfig:
    """The rule agent's knobs: what it assumes of its body and camera, and its thresholds.

    Where each value comes from (figures: ``benchmarks/rule_agent_sr.py --split val_seen --episodes 200
    --workers 1 [--set NAME=VALUE]`` on the lsi preset, seed 0, 2026-12-15; the committed values give
    SR 0.775, NDTW 0.383, NDTW 3m 0.518, SPL 0.581 there):

    - **Facts of the body and camera** (the simulated robot's, ``SimConfig``'s defaults; set them to yours):
      ``hfov_deg``, ``camera_height_m``, ``max_depth``, ``agent_radius``. ``body_radius`` is the radius and a
      5 cm margin, chosen, not measured.
    - **Copies of the hint sensor's numbers**: ``crop_margin`` (``HintConfig.crop_margin``).
    - **Copies of the sign generator's numbers** (``signnav.signage.placement``), i.e. knowledge of
      signnav's signage rather than of signs in general:
      ``hanging_goal_m`` (a hanging arrival mark hangs 1.5 m beyond its goal there; the generic 0, the goal
      under the mark, costs SR 0.775 -> 0.495 on val_seen, NDTW 0.383 -> 0.368);
      ``wall_goal_range_m`` (a wall arrival mark is on the wall up to 4 m beyond its goal; the generic
      (0.5, 5.0) costs SR 0.775 -> 0.770, NDTW 0.383 -> 0.382: nearly nothing, as the goal is found by the
      room's shape within that range); ``wall_turn_m`` and ``hanging_turn_m`` (a wall face is at most 3 m
      beyond its decision point's centre, a hanging one at most 0.6 of the decision radius before it; the
      generic 0.5 and 0, turning at the sign, cost SR 0.775 -> 0.610, NDTW 0.383 -> 0.236).
    - **Measured on val_seen** (the retune of 2026-12-15, 200 episodes, one value changed at a time):
      ``give_up_steps``, ``detour_steps``, ``corner_cut_m``, ``explore_rescan_m``, ``novelty_weight``,
      ``corridor_weight`` (0: off, so ``corridor_radius_m`` has no effect), ``arrow_prior`` (0: off) and
      ``max_reading_angle_deg``.
    - **Measured on val_seen in session 36** (2026-12-25, with the rule agent's records of all 3,200):
      ``wall_goal_rise`` (0.5 -> 0.1: SR 0.754 -> 0.763, then the steep-fall test of a room's far wall
      0.766) and ``stop_radius`` (0.45 -> 0.15, chosen from 0.15-0.45 on 800, confirmed on the other 2,400:
      0.769 -> 0.779; benchmarks/README.md "The rule agent's goals and stops").
    - **Measured on val_seen in session 37** (2026-12-25): ``min_read_score`` 0.5, set by hand when the
      agent was written, kept: 0.6, 0.7 and 0.8 on 800 episodes gave SR 0.7975, 0.7875 and 0.780 against
      0.795, and 0.6 on the other 2,400 0.769 against 0.770 (13 won, 14 lost). Reads scored 0.5-0.6 are
      right about two times in three (0.8-0.9: 99 %), yet trusting fewer of them costs more than it saves
      (benchmarks/README.md "The rule agent's reading threshold").
      ``min_clipped_read_score`` 0.75, set by hand, kept: 0.6 and 0.9 changed no episode's success of the
      800. ``novelty_weight``, ``explore_rescan_m`` and ``arrow_prior`` measured again on the same 800 and
      kept (1.0 / 4.0: 0.796 / 0.794; 3.0 / 6.0: 0.770 / 0.781; 1.0: 0.7975; against 0.795).

    Attributes:
        hfov_deg: the camera's horizontal field of view, degrees.
        camera_height_m: the camera's height above the floor.
        max_depth: the depth image's clipping distance.
        agent_radius: the agent's radius (m), which a forward step stops short by at a wall.
        body_radius: half the width (m) the agent keeps free ahead of it (its radius and a margin).
        crop_margin: the fraction of the glyph's size the hint crop shows beyond each side of it.
        min_read_score: a template match below this is not trusted.
        min_clipped_read_score: nor one below this of an arrival mark the image border cuts (no arrow is
            read from a cut glyph).
        hanging_goal_m: a hanging arrival mark hangs this far beyond its goal.
        wall_goal_range_m: (least, most) distance of a goal from its wall-mounted arrival mark, as the agent
            assumes it (the signage puts them 1.2 to 3.9 m apart; at most 3.3 m is within 1 m of nearly all).
        wall_goal_rise: along a wall mark's normal, the clearance from the walls counts as still rising
            while it grows by at least this per metre; where it stops rising the plateau, and the goal's
            estimate, begins (:func:`~signnav.agents.rule.geometry.arrival_goal`); a wall ends it where the
            clearance falls at least as steeply. 0.1, chosen on val_seen (0.5 before, set by hand, under
            which a room seen at a slant, whose clearance rises more slowly, had its goal put at the near
            end of the range).
        wall_turn_m: a wall face's decision point is this far in front of it.
        hanging_turn_m: a hanging face's decision point is this far beyond it.
        stop_radius: STOP when the estimated goal is this near (or twice this near and more than 45
            degrees off the heading).
        explore_rescan_m: without a sign, look around again after walking this far.
        give_up_steps: a turn point not come nearer to in this many steps is taken as reached.
        detour_steps: a goal not come nearer to in this many steps is made for round what is in the way.
        corner_cut_m: an arrow's directive makes for this far beyond the decision point along the way out.
        max_reading_angle_deg: an arrow on a face seen farther than this from its normal is not followed.
        novelty_weight: a look round's way scores this much more per metre (up to 3) that its end is from
            where the agent has been.
        corridor_weight: and this much more per metre (up to 6) that a body of ``corridor_radius_m`` could go
            along it.
        corridor_radius_m: half the width (m) of a way that counts as a corridor rather than a doorway.
        arrow_prior: a look round's way scores this much more the nearer it is to the last arrow's heading.
    """

    hfov_deg: float = 90.0
    camera_height_m: float = 1.25
    max_depth: float = 10.0
    agent_radius: float = 0.2
    body_radius: float = 0.25
    crop_margin: float = 0.1
    min_read_score: float = 0.5
    min_clipped_read_score: float = 0.75
    hanging_goal_m: float = 1.5
    wall_goal_range_m: tuple[float, float] = (1.15, 3.3)
    wall_goal_rise: float = 0.1
    wall_turn_m: float = 1.4
    hanging_turn_m: float = 1.1
    stop_radius: float = 0.15
    explore_rescan_m: float = 4.0
    give_up_steps: int = 40
    detour_steps: int = 30
    novelty_weight: float = 2.0
    corridor_weight: float = 0.0
    corridor_radius_m: float = 0.75
    arrow_prior: float = 0.0
    corner_cut_m: float = 1.0
    max_reading_angle_deg: float = 90.0

    def __post_init__(self) -> None:
        for item in fields(self):
            value = getattr(self, item.name)
            if item.type == "int":
                if not _is_whole(value) or value < 0:
                    raise ValueError(
                        f"RuleAgentConfig.{item.name} must be a whole number >= 0, got {value!r}"
                    )
            elif item.type == "float":
                if not _is_real(value) or value < 0:
                    raise ValueError(f"RuleAgentConfig.{item.name} must be a number >= 0, got {value!r}")
            elif item.type.startswith("tuple"):
                if not (
                    isinstance(value, (tuple, list)) and len(value) == 2 and all(_is_real(v) for v in value)
                ):
                    raise ValueError(f"RuleAgentConfig.{item.name} must be a pair of numbers, got {value!r}")
                object.__setattr__(self, item.name, tuple(float(v) for v in value))  # JSON gives a list
        if not 10.0 <= self.hfov_deg <= 170.0:
            raise ValueError(f"RuleAgentConfig.hfov_deg must be in [10, 170], got {self.hfov_deg}")
        if self.body_radius <= 0 or self.stop_radius <= 0:
            raise ValueError("RuleAgentConfig.body_radius and stop_radius must be positive")
        if not 0.0 <= self.wall_goal_rise <= 10.0:
            raise ValueError(f"RuleAgentConfig.wall_goal_rise must be in [0, 10], got {self.wall_goal_rise}")
        if not 0 < self.wall_goal_range_m[0] <= self.wall_goal_range_m[1]:
            raise ValueError(
                f"RuleAgentConfig.wall_goal_range_m must be (least, most) > 0, got {self.wall_goal_range_m}"
            )


def _is_real(value: object) -> bool:
    """A finite real number (numpy's too), not a bool."""
    real = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
    return real and math.isfinite(value)


def _is_whole(value: object) -> bool:
    """An integer (numpy's too), not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))
