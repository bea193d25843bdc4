"""The walking checks of a replay (`docs/contract.md` section 3b): footsteps, ZMP, and the
walking joint trajectory of a walk or displace step that has walking fields.

In order (the ``check`` names of a violation in brackets):

- [``walking_fields``] the plan has its top-level ``walking`` with the robot's sole and CoM
  height; the step's period is the plan's; its ``zmp``, ``com`` and trajectory rows are one
  every ``dt`` from 0, as many of each; its timing is possible (below).
- [``footsteps``] `envmanip_tamp.walking.footstep_check.check_footsteps` from the stance at
  the path's first pose to the stance at its last: the feet alternate, each step within the
  step limits of the support foot and at least one step duration after the one before,
  every sole plate and every swing's sweep inside the bounds and clear of the fixed geometry
  and of the objects where they stand (the carried object left out), both feet on the final
  stance; carrying, every sole also clears the carried object placed for that footstep's
  stance (`envmanip_tamp.walking.footstep_check.carried_clear`). A displace step walks with
  `envmanip_tamp.walking.steps.carrying`'s parameters, as the planner does.
- [``zmp``] the timeline: the time before the first footstep beyond the start hold and one
  step is a standing transition from the posture before, the time after the last footstep's
  double support and settling one into the posture after (`_timeline`). While walking,
  every ``zmp`` row is inside the support polygon of its time (the ``sole`` rectangle of the
  support foot in single support, the hull of both in double support) with
  `envmanip_tamp.walking.zmp.ZMP_MARGIN`; in a standing transition the motion is
  quasi-static: the CoM accelerates by at most
  `envmanip_tamp.walking.motion.QUASI_STATIC_ACCELERATION` and the ZMP rows are its floor
  projection (within `envmanip_tamp.walking.motion.QUASI_STATIC_ZMP`).
- the trajectory, every vector: [``joint_limit``]; placed with the support foot's sole flat on
  its footstep (the right one in double support), [``sole_tracking``] in double support the
  other sole within `SOLE_TOLERANCE` of its footstep and level, in single support the swing
  sole above the floor; [``com_tracking``] the CoM within `COM_TOLERANCE` of the ``com`` row
  in x and y (the pattern leaves the height to the whole-body motion); [``balance``] in a
  standing transition, the CoM at least ``MIN_MARGIN`` inside the soles' support polygon;
  [``collision``] the robot's links clear of the scene (the carried object left out) and
  [``self_collision``] of each other; then [``joint_continuity``] as for every trajectory.

The ZMP rows are checked at the plan's period ``dt``; the planner checks its pattern at the
control period (5 ms) too. Units: m, rad, s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from envmanip_tamp.backends.ik_tasks import level_pose
from envmanip_tamp.backends.pinocchio_robot import polygon_margin
from envmanip_tamp.plan.model import DisplaceStep, Plan, WalkStep
from envmanip_tamp.validation.balance import BodyChecks
from envmanip_tamp.validation.base import LIMIT_TOLERANCE, MIN_MARGIN, Violation
from envmanip_tamp.walking.footstep_check import carried_clear, check_footsteps
from envmanip_tamp.walking.footsteps import START_HOLD
from envmanip_tamp.walking.motion import QUASI_STATIC_ACCELERATION, QUASI_STATIC_ZMP, placed_on
from envmanip_tamp.walking.pattern import SETTLE
from envmanip_tamp.walking.steps import (
    Feet,
    Footstep,
    carrying,
    obstacle_test,
    other,
    stance_feet,
    support_states,
)
from envmanip_tamp.walking.zmp import ZMP_MARGIN, SupportPhase, support_phases, zmp_margin
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.se2 import Pose2D, relative

SOLE_TOLERANCE = 0.005
"""How far (m) a grounded sole may be from its footstep (issue 11: 5 mm)."""
SOLE_TILT = 0.01
"""How much (rad) a grounded sole may be tilted or turned from its footstep."""
COM_TOLERANCE = 0.01
"""How far (m) the trajectory's CoM may be from the ``com`` rows, in x and y (issue 11: 1 cm)."""
TIME_TOLERANCE = 1e-6
"""Slack (s) on row times (plan files round to 1e-6)."""
FLOOR_TOLERANCE = 1e-3
"""How far (m) below the floor a swinging sole may dip."""



def check_walking(body: BodyChecks, plan: Plan, i: int, step: WalkStep | DisplaceStep,
                  poses: dict[str, tuple[float, float, float]]) -> Violation | None:
    """The walking checks of step ``i`` (see the module docstring); ``poses``: where every
    object stands during the step (the carried one where the step begins)."""
    scene, robot = body.scene, body.robot
    params = scene.robot.walking
    walking = step.walking
    if walking is None:
        return None
    if params is None:
        return Violation(i, "walking_fields", f"robot {scene.robot.name!r} has no walking parameters")
    found = _fields(plan, i, step, params)
    if found is not None:
        return found
    path = step.path
    start, stance = stance_feet(Pose2D(*path[0]), params), stance_feet(Pose2D(*path[-1]), params)
    footsteps = tuple(Footstep(f.side, Pose2D(*f.pose), f.t) for f in walking.footsteps)
    carried = step.object if isinstance(step, DisplaceStep) else None
    params = carrying(params) if carried is not None else params  # the planner's rule for carries
    problem = check_footsteps(footsteps, start, stance, params, _sole_test(body, poses, carried))
    if problem is None and isinstance(step, DisplaceStep):
        ungrip = relative(Pose2D(*step.path[0]), Pose2D(*step.object_path[0]))
        shape = scene.movable_named(step.object).type.shape
        problem = carried_clear(footsteps, params, shape, ungrip)
    if problem is not None:
        return Violation(i, "footsteps", problem)
    joints = np.asarray(step.trajectory, dtype=float)
    if joints.shape[1:] != (len(robot.joint_names),):
        return None  # the plan reader and the `trajectory` check report it
    outside = np.argwhere((joints < body.lower - LIMIT_TOLERANCE) | (joints > body.upper + LIMIT_TOLERANCE))
    if len(outside):
        k, j = (int(v) for v in outside[0])
        return Violation(i, "joint_limit", f"vector {k}: {robot.joint_names[j]} at {joints[k, j]:.4f}, "
                         f"limits [{body.lower[j]:.4f}, {body.upper[j]:.4f}]")
    timeline = _timeline(footsteps, start, params, walking.duration, walking.dt)
    if isinstance(timeline, str):
        return Violation(i, "walking_fields", timeline)
    phases = timeline
    margin = zmp_margin(np.asarray(walking.zmp), phases, params)
    if margin.margin < ZMP_MARGIN - 1e-6:
        return Violation(i, "zmp", f"{margin.describe()}, at least {ZMP_MARGIN * 1000:.0f} mm needed")
    support = support_states(footsteps, start, params, np.asarray(walking.com)[:, 0])
    return _trajectory(body, i, step, joints, support, phases, carried)


def _timeline(footsteps: Sequence[Footstep], start: Feet, params, duration: float,
              dt: float) -> tuple | str:
    """The support phases of a walking step (`envmanip_tamp.walking.zmp.support_phases`) with
    its standing transitions, which its timing tells: the time before the first footstep
    beyond the start hold and one step is the transition into walking, the time after the
    last footstep's double support and settling the transition out of it (a walk without
    footsteps is one standing transition). Or why the timing is impossible."""
    if not footsteps:
        return (SupportPhase(0.0, duration, (start.left, start.right), start.midpoint(), start.midpoint(),
                             walking=False),)
    lead = footsteps[0].t - START_HOLD - params.step_duration
    if lead < -TIME_TOLERANCE:
        return (f"the first footstep lands at {footsteps[0].t:.3f} s, before the start hold and one step "
                f"({START_HOLD + params.step_duration:.3f} s)")
    lead = max(0.0, lead)
    walk = support_phases([Footstep(f.side, f.pose, f.t - lead) for f in footsteps], start, params, SETTLE)
    tail = duration - lead - walk[-1].end
    if tail < -dt / 2.0:
        return (f"the walk lasts {duration:.3f} s, less than its footsteps need "
                f"({lead + walk[-1].end:.3f} s with the settling)")
    mid = start.midpoint()
    return support_phases(footsteps, start, params, SETTLE, start_point=mid if lead > TIME_TOLERANCE else None,
                          end_point=mid if tail > dt / 2.0 else None, lead=lead if lead > TIME_TOLERANCE else 0.0,
                          tail=max(0.0, tail) if tail > dt / 2.0 else 0.0)


def _fields(plan: Plan, i: int, step: WalkStep | DisplaceStep, params) -> Violation | None:
    """[``walking_fields``] the step's rows against the plan's ``walking`` and the robot's."""
    walking, summary = step.walking, plan.walking
    if summary is None:
        return Violation(i, "walking_fields", "the step has walking fields but the plan has no 'walking'")
    if tuple(summary.sole) != tuple(params.sole) or abs(summary.com_height - params.com_height) > 1e-6:
        return Violation(i, "walking_fields", f"the plan's walking sole {list(summary.sole)} and CoM height "
                         f"{summary.com_height} are not the robot's {list(params.sole)}, {params.com_height}")
    if abs(walking.dt - summary.dt) > TIME_TOLERANCE:
        return Violation(i, "walking_fields", f"dt {walking.dt} differs from the plan's {summary.dt}")
    rows = len(walking.com)
    if rows < 2 or len(walking.zmp) != rows or len(step.trajectory) != rows:
        return Violation(i, "walking_fields", f"{len(walking.zmp)} zmp rows, {rows} com rows and "
                         f"{len(step.trajectory)} joint vectors (as many of each, at least 2)")
    for name, table in (("zmp", walking.zmp), ("com", walking.com)):
        for k, row in enumerate(table):
            if abs(row[0] - k * walking.dt) > TIME_TOLERANCE:
                return Violation(i, "walking_fields", f"{name} row {k} at t = {row[0]:.6f} s, expected "
                                 f"{k * walking.dt:.6f} s (one row every dt = {walking.dt} s)")
    if walking.footsteps and walking.footsteps[-1].t > walking.duration + TIME_TOLERANCE:
        return Violation(i, "walking_fields", f"the last footstep lands at {walking.footsteps[-1].t:.3f} s, "
                         f"after the walk's end {walking.duration:.3f} s")
    return None


def _sole_test(body: BodyChecks, poses: dict[str, tuple[float, float, float]], carried: str | None):
    """A sole plate's collision test: outside the bounds, or overlapping fixed geometry or an
    object where it stands (``carried`` left out)."""
    scene = body.scene
    obstacles = [Footprint.of_shape(f.shape, f.pose) for f in scene.fixed]
    obstacles += [Footprint.of_shape(obj.type.shape, Pose2D(*poses[obj.name]))
                  for obj in scene.movable if obj.name != carried]
    return obstacle_test(obstacles, scene.bounds)


def _trajectory(body: BodyChecks, i: int, step: WalkStep | DisplaceStep, joints: np.ndarray,
                support: list[tuple[str, Pose2D, bool, Feet]], phases, carried: str | None) -> Violation | None:
    """[``sole_tracking``, ``com_tracking``, ``balance``, ``collision``, ``self_collision``]
    every vector of the walking trajectory (see the module docstring)."""
    robot = body.robot
    com_rows = np.asarray(step.walking.com)
    zmp_rows = np.asarray(step.walking.zmp)
    standing = [(p.start, p.end) for p in phases if not p.walking]
    still = np.array([any(a - TIME_TOLERANCE <= t <= b + TIME_TOLERANCE for a, b in standing)
                      for t in com_rows[:, 0]], dtype=bool)
    inner = np.array([any(a + TIME_TOLERANCE < t < b - TIME_TOLERANCE for a, b in standing)
                      for t in com_rows[:, 0]], dtype=bool)  # the walking motion's own rows at the ends
    found = _quasi_static(i, com_rows, zmp_rows, inner, step.walking.dt)
    if found is not None:
        return found
    ignore = (carried,) if carried else ()
    for k, (side, pose, swinging, feet) in enumerate(support):
        q = placed_on(robot, joints[k], side, pose)
        soles = robot.foot_sole_poses(q)
        free = soles[other(side)]
        if swinging:
            if free.translation[2] < -FLOOR_TOLERANCE:
                return Violation(i, "sole_tracking", f"vector {k}: the swinging {other(side)} sole is "
                                 f"{-free.translation[2] * 1000:.1f} mm below the floor")
        else:
            target = feet.of(other(side))
            drift = math.hypot(free.translation[0] - target.x, free.translation[1] - target.y)
            drift = math.hypot(drift, free.translation[2])
            turn = _angle(free.rotation, level_pose((target.x, target.y, 0.0), target.yaw).rotation)
            if drift > SOLE_TOLERANCE or turn > SOLE_TILT:
                return Violation(i, "sole_tracking", f"vector {k}: the {other(side)} sole is "
                                 f"{drift * 1000:.1f} mm and {turn * 1000:.1f} mrad off its footstep "
                                 f"(at most {SOLE_TOLERANCE * 1000:.0f} mm, {SOLE_TILT * 1000:.0f} mrad)")
        com = robot.com(q)
        off = math.hypot(com[0] - com_rows[k, 1], com[1] - com_rows[k, 2])
        if off > COM_TOLERANCE:
            return Violation(i, "com_tracking", f"vector {k}: the CoM is {off * 100:.2f} cm from the "
                             f"pattern's (at most {COM_TOLERANCE * 100:.0f} cm)")
        if still[k]:
            margin = polygon_margin(robot.support_polygon(q), com[:2])
            if margin < MIN_MARGIN:
                return Violation(i, "balance", f"vector {k} (standing): CoM {margin * 100:.2f} cm inside "
                                 f"the support polygon, {MIN_MARGIN * 100:.1f} cm needed")
        found = body.collisions(i, k, q, ignore)
        if found is not None:
            return found
    return None


def _quasi_static(i: int, com: np.ndarray, zmp: np.ndarray, still: np.ndarray, dt: float) -> Violation | None:
    """[``zmp``] in the standing transitions (``still`` rows), the motion is quasi-static: the
    CoM accelerates by at most `QUASI_STATIC_ACCELERATION` (second differences of the ``com``
    rows) and the ``zmp`` rows are its floor projection within `QUASI_STATIC_ZMP`."""
    off = np.linalg.norm(zmp[:, 1:3] - com[:, 1:3], axis=1)
    bad = np.flatnonzero(still & (off > QUASI_STATIC_ZMP + 1e-6))
    if len(bad):
        k = int(bad[0])
        return Violation(i, "zmp", f"row {k} (standing): the ZMP is {off[k] * 1000:.1f} mm from the CoM "
                         f"(at most {QUASI_STATIC_ZMP * 1000:.0f} mm in a quasi-static transition)")
    if len(com) >= 3:
        acceleration = np.linalg.norm(com[2:, 1:3] - 2.0 * com[1:-1, 1:3] + com[:-2, 1:3], axis=1) / dt**2
        inside = still[1:-1] & still[:-2] & still[2:]
        bad = np.flatnonzero(inside & (acceleration > QUASI_STATIC_ACCELERATION * 1.05 + 1e-3))
        if len(bad):
            k = int(bad[0]) + 1
            return Violation(i, "zmp", f"row {k} (standing): the CoM accelerates by {acceleration[k - 1]:.3f} "
                             f"m/s^2, more than a quasi-static transition's {QUASI_STATIC_ACCELERATION} m/s^2")
    return None


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle (rad) of the rotation between rotation matrices ``a`` and ``b``."""
    cosine = (float(np.trace(a @ b.T)) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, cosine)))
