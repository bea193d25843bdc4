"""Plan validation (`docs/contract.md` section 3): replay a plan in the scene and check every invariant.

:func:`validate_plan` replays the steps in order, moving the objects as the plan moves them
(they start where the scene puts them), and returns the first :class:`Violation` found, or
None for a valid plan. It is the one definition of a correct plan: ``envmanip validate`` and
every planner call it before reporting ``solved``.

What is checked, per step, in this order (the ``check`` names of a violation in brackets):

- the plan: status ``solved`` with at least one step [``status``]; ``joint_names`` equal to
  the robot's joint names, the layout of every trajectory vector [``joint_names``].
- where the robot is: the first step's base path begins at the scene's start, each later
  one where the previous ended (``START_TOLERANCE``) [``start``, ``continuity``]; a grasp's
  ``stance`` is the robot's current pose; a release is made where the displace path ended.
- what is held: a grasp takes an object of the scene with the hands free, a displace and
  a release handle the object held, a walk is made with the hands free [``holding``].
- walking: the straight interpolation of every base path, densified so that no point of the
  robot within its half diagonal (0.36 m for HRP-2) of its centre moves more than ``CHECK_STEP`` (heading the short way),
  keeps the walking footprint off fixed geometry, off the movables where they stand at that
  time and inside the bounds [``base_collision``]. During a displace step the object moved
  is left out of this check.
- displacing: ``from`` is the object's current pose [``from_pose``]; ``object_path`` runs
  from ``from`` to ``to`` [``object_path``]; the step begins in the grasp's last posture
  [``joint_jump_between_steps``]; after the walking check (above), the carried object in 3-D:
  its collision parts, attached to a holding hand with the pose relative to it they had at the
  end of the grasp, touch no fixed geometry, no other movable's parts and no link of the robot
  but the holding hands and forearms (`carried.FOREARM_JOINTS`), for every trajectory vector
  at the path's first pose and, the last vector held, at every pose of the base path densified
  likewise (the floor is not an obstacle) [``carried_object_collision``]; the object's
  footprint, densified along ``object_path``, touches no fixed geometry and no other movable
  and stays inside the bounds [``object_collision``]; the
  object stays rigidly with the robot: the base and object paths have the same number of
  waypoints and the object's pose relative to the base is the same at each of them within
  ``HELD_TOLERANCE`` (m) and ``HELD_YAW_TOLERANCE`` (rad) [``held_rigid``]; ``to`` is within
  the object's range of its scene pose [``range``].
- pushing (a push step, hands free): the same ``from_pose``, ``object_path``, walking,
  ``object_collision``, ``held_rigid`` and ``range`` checks as displacing; at the start the
  robot's footprint clears the object, which stands ahead of it, within the footprint's
  width [``push_contact``]; the robot walks straight ahead: its heading stays that of the
  first waypoint within ``HELD_YAW_TOLERANCE`` and no segment strays sideways more than
  ``HELD_TOLERANCE`` or goes backwards [``push_direction``].
- trajectories (required non-empty for grasp, displace and release) [``trajectory``]: the
  first vector equals the last vector of the latest earlier step with a trajectory within
  ``JOINT_JUMP_TOLERANCE`` (walk and push steps carry the posture over) [``joint_jump_between_steps``];
  each
  joint vector within the joint limits (``LIMIT_TOLERANCE``) [``joint_limit``]; standing at
  the step's stance (grasp: ``stance``; displace: the first pose of its path, the
  trajectory being held while walking; release: the last pose of the displace path) with
  both soles where the nominal posture puts them (``FOOT_TOLERANCE``) [``feet``] and the
  centre of mass at least ``MIN_MARGIN`` inside their support polygon [``balance``]; free of
  collision with the environment (FCL, the handled object left out) [``collision``] and
  of self collision (FCL, the link pairs PyBullet's test makes) [``self_collision``]; then no joint moves more than
  ``MAX_JOINT_STEP`` (0.1 rad, the planner's motion resolution, + ``JOINT_STEP_TOLERANCE``)
  between consecutive vectors [``joint_continuity``].
- walking patterns (walk and displace steps with walking fields, `docs/contract.md` section
  3b): footsteps, timeline, ZMP, and the walking joint trajectory vector by vector
  [``walking_fields``, ``footsteps``, ``zmp``, ``sole_tracking``, ``com_tracking``, ...],
  see `walking`; such a displace step's posture checks are the walking trajectory's, and the
  carried object is checked in its last (holding) posture along the path. Without walking
  fields, a displace step's holding posture (its last vector) keeps the robot's links off the
  scene at every pose of its base path densified for `HELD_REACH` [``collision``].
- grasping: at the end of the grasp trajectory every hand of some grasp of the object's
  type is within ``GRASP_TOLERANCE`` of its grasp point [``grasp_point``].
- the end: no object is still held [``holding``]; the last base pose reaches the goal
  within its tolerances (heading only if the goal has one) [``goal``]; ``displaced`` lists
  the displace steps' objects in order [``displaced``].

A trajectory vector carries joints only: the validator puts the free-flyer base where the
right sole lands on its stance pose, then checks the left sole (``feet``).

Violations at a step carry its index (0-based) in ``plan.steps``; plan-level ones carry
``None`` (``displaced`` is reported after the steps, ``goal`` at the last step). Units: m, rad.

The package: `base` (the `Violation`, its `CHECKS`, the tolerances), `paths` (floor geometry:
base and object paths, rigid holding, range, pushing), `balance` (whole-body trajectories:
limits, feet, balance, collisions, grasp points), `continuity` (joint continuity inside and
across steps), `carried` (the carried object in 3-D), `walking` (walking patterns) and `replay`
(the replay of the steps and `validate_plan`).
"""

from envmanip_tamp.validation.base import (
    CHECK_STEP,
    CHECKS,
    FOOT_TOLERANCE,
    GRASP_TOLERANCE,
    HELD_TOLERANCE,
    HELD_YAW_TOLERANCE,
    LIMIT_TOLERANCE,
    MIN_MARGIN,
    START_TOLERANCE,
    START_YAW_TOLERANCE,
    ValidationTimeout,
    Violation,
)
from envmanip_tamp.validation.continuity import JOINT_JUMP_TOLERANCE, JOINT_STEP_TOLERANCE, MAX_JOINT_STEP
from envmanip_tamp.validation.replay import validate_plan

__all__ = [
    "CHECKS", "CHECK_STEP", "FOOT_TOLERANCE", "GRASP_TOLERANCE", "HELD_TOLERANCE",
    "HELD_YAW_TOLERANCE", "JOINT_JUMP_TOLERANCE", "JOINT_STEP_TOLERANCE", "LIMIT_TOLERANCE",
    "MAX_JOINT_STEP", "MIN_MARGIN", "START_TOLERANCE",
    "START_YAW_TOLERANCE", "ValidationTimeout", "Violation", "validate_plan",
]
