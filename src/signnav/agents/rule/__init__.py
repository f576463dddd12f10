"""The rule-based baseline: read the arrow, walk to the sign's decision point, turn the way it points.

After the rule-based agent of "No Map No Problem" (Liang et al. 2020), as the SignNav paper uses it: no map,
hand-made rules that tie what a sign says to points remembered in the agent's own odometry frame. Per step it

1. integrates its own actions into a pose (x, y, heading) from where the episode started: turns of 15
   degrees, forward steps of 0.25 m, counted shorter when the depth showed less room ahead and as nothing
   when the depth image did not change (something beside the agent, out of view, held it);
2. turns the depth image into a scan (the nearest obstacle of each column between the floor and head
   height) and keeps, per heading it can face, how far it could walk that way from where it is;
3. when a hint is shown, reads its arrow by matching the binarised crop against templates drawn with
   :func:`signnav.scenes.textures.arrow_glyph` (shifted, scaled and sheared a little), and puts the sign face
   in the odometry frame from the depth inside the hint box: where it is, which way it faces (a line fitted
   to the box's columns), and whether it hangs (above head height, nothing just beside it) or is on a wall.

The rules, the first that applies:

- an *arrival* mark has been read: make for the goal in front of it and STOP within ``stop_radius`` of it.
  A hanging mark hangs 1.5 m beyond its goal; a wall one faces its room, whose goal is in the middle, so the
  agent looks round once near it and takes the middle of the stretch of the mark's normal line that is
  farthest from the walls seen (the start of that stretch where it runs on, as in a corridor's dead end);
- an arrow has been read: walk to the decision point of its face (in front of a wall face, beyond a hanging
  one), then turn to the face's approach heading plus the arrow's turn (0, 45, 90 or 180 degrees) and
  follow the corridor that way. "back" read on the face's own approach turns round at once. A nearer face
  read on the way replaces the directive, a farther one does not, nor one beside or behind a decision point
  just passed, nor any face of a decision point already passed;
- a sign is seen that cannot be read (its glyph cut by the image border) and no arrow is known: walk
  towards it;
- nothing useful is known: turn a full circle, looking for signs and recording the obstacles round about,
  then make for the open way (a corridor, a doorway) that leads farthest into places not yet visited, and
  follow it; look round again after ``explore_rescan_m`` or when stuck.

Steering picks, among the 24 headings, the one nearest the wanted heading with enough free room (unknown
headings are tried), and steps forward rather than turn back and forth. The agent reads only the
observation's ``depth``, ``hint``, ``hint_box`` and ``hint_visible``, and of the episode only the
destination's name (the hint is already for it).

The package holds, one idea a module: :mod:`.arrows` (reading the arrow class from the hint crop),
:mod:`.geometry` (sign faces, free space and goals from depth, odometry helpers), :mod:`.config` (the
agent's knobs), :mod:`.memory` (what the agent keeps between steps) and :mod:`.agent` (the rules themselves).
"""

from signnav.agents.rule.agent import RuleAgent
from signnav.agents.rule.config import RuleAgentConfig

__all__ = ["RuleAgent", "RuleAgentConfig"]
