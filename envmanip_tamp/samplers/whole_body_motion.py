"""Whole-body motion (paper VII-B): balanced, collision-free posture sequences at a stance.

The robot stands with both soles fixed where the nominal posture at the stance puts them.
:func:`plan_whole_body_motion` joins two such postures by a sequence in which every posture
is inside the joint limits, has its soles within ``foot_tolerance`` of the stance's (and
level), its centre of mass at least ``min_margin`` inside the support polygon and passes the
caller's ``valid`` check (environment and self collision), and consecutive postures differ by
at most ``max_step_rad`` in every joint. A sequence failing any of this is never returned.

How. The planning coordinates ``x`` are the joints that move a hand and no sole (for hrp2 the
chest and both arms) plus, when the two postures differ elsewhere, a blend coordinate ``s``
(scaled so that a unit of it moves the other joints by at most a radian). The posture of ``x``
is its *projection*: the blend of the start and goal postures at ``s`` (base and the other
joints) with the planned joints set to ``x``, then a few whole-body IK steps
(:func:`~envmanip_tamp.backends.whole_body_ik.solve_ik`, only the free-flyer and the legs
moving, pulled towards the blend) that put the soles back on the stance and the centre of
mass inside the shrunk support polygon. The projection starts from the blend alone, so it is a
function of ``x``: planning in ``x`` and checking projected postures is consistent.

1. The straight line from start to goal in ``x`` is sampled so that every coordinate steps by
   at most ``max_step_rad``, every sample is projected and checked, and a pair of neighbours
   whose projected joints still differ by more is bisected (``refine_depth`` times at most).
2. If a posture of it fails, RRT-Connect plans in ``x`` with the same motion resolution
   (:func:`~envmanip_tamp.backends.ompl_joint_planning.plan_joint_path`), the path is
   shortcut, and resampled, projected and checked as in 1; if that dense check fails, the
   planner's unshortened path is tried, then a new planning round (``budget.attempts``).

The phases of a displacement (reach, lift, release) are built from it and from straight hand
motions in :mod:`envmanip_tamp.samplers.motion_phases`. :class:`PostureChecker` (and
:func:`check_posture`) is the one definition of an acceptable posture, for the plan validator
too.

A stance is the base's floor pose (x, y, yaw), as for
:func:`~envmanip_tamp.samplers.whole_body_ik.solve_grasp_posture`. Configurations are in
:class:`~envmanip_tamp.backends.pinocchio_robot.PinocchioRobot`'s layout (base position,
quaternion x y z w, joints in ``robot.joint_names`` order). Units: m, rad, s.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from envmanip_tamp.backends.ompl_joint_planning import interpolate_joints, plan_joint_path
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot, polygon_margin
from envmanip_tamp.backends.whole_body_ik import (
    IkProblem,
    IkSettings,
    QpWorkspace,
    problem_structure,
    solve_ik,
    supporting_joints,
)
from envmanip_tamp.samplers.base import Budget, Failure, Outcome
from envmanip_tamp.world.robot import SIDES
from envmanip_tamp.world.shapes import Pose2D

__all__ = [
    "MAX_STEP_RAD", "MotionSettings", "PostureChecker", "PostureFault", "PostureSequence", "Valid",
    "check_posture", "joint_step", "plan_whole_body_motion", "posture_fault",
]

Valid = Callable[[np.ndarray], bool]
"""``valid(q)``: True if configuration ``q`` (nq,) is free of environment and self collision."""

MAX_STEP_RAD = 0.1
"""Default largest change (rad) of any joint between consecutive postures of a sequence."""


@dataclass(frozen=True, slots=True)
class MotionSettings:
    """What a posture sequence must keep, and how it is searched.

    min_margin: CoM distance inside the support polygon required (m). foot_tolerance: sole
    centre distance from its stance pose accepted (m); foot_tilt: sole rotation from it
    accepted (rad). projection: the IK settings of the projection (its margin a little above
    ``min_margin``, so projected postures keep it). refine_depth: bisections allowed between
    two neighbouring postures whose joints differ by more than the step. range_rad:
    RRT-Connect's extension step (rad, L2 in the planning coordinates; None for OMPL's
    default). simplify: the path shortening (a name in
    ``envmanip_tamp.backends.ompl_planning.SIMPLIFIERS``). max_checks: posture checks per
    planning round (reproducible, unlike the clock; None for no limit). cartesian_step: hand
    travel (m) between IK waypoints of a straight hand motion
    (:func:`~envmanip_tamp.samplers.motion_phases.cartesian_motion`); hand_ik: the IK settings of
    those waypoints (a tighter position tolerance than a grasp's, so the hands follow the
    line, and more damping, so that each waypoint's posture stays close to the previous).
    """

    min_margin: float = 0.02
    foot_tolerance: float = 1e-3
    foot_tilt: float = 1e-3
    projection: IkSettings = IkSettings(margin=0.021, w_posture=1e-2, max_iterations=12)
    refine_depth: int = 4
    range_rad: float | None = None
    simplify: str = "shortcut"
    max_checks: int | None = None
    cartesian_step: float = 0.01
    hand_ik: IkSettings = IkSettings(position_tolerance=0.002, damping=1e-3)


@dataclass(frozen=True, slots=True)
class PostureFault:
    """Why a posture is not acceptable: the failure kind and what exactly is wrong."""

    failure: Failure
    detail: str

    def __str__(self) -> str:
        return f"{self.failure}: {self.detail}"


@dataclass(frozen=True, slots=True)
class PostureSequence:
    """A whole-body posture sequence at one stance.

    q: full configurations (nq each), first to last. method: how it was found, ``straight``
    (projected straight line), ``rrtconnect`` or ``cartesian`` (straight hand motion), joined
    by ``+`` for a concatenation of phases.
    """

    q: tuple[tuple[float, ...], ...]
    method: str

    def __post_init__(self) -> None:
        if not self.q:
            raise ValueError("a posture sequence has at least one posture")

    @classmethod
    def of(cls, postures: Sequence[np.ndarray], method: str) -> PostureSequence:
        """The sequence of configurations ``postures`` (arrays, nq each)."""
        return cls(tuple(tuple(float(v) for v in q) for q in postures), method)

    def __len__(self) -> int:
        return len(self.q)

    def configurations(self) -> np.ndarray:
        """The configurations as a new (N, nq) array."""
        return np.array(self.q, dtype=float)

    def joints(self) -> np.ndarray:
        """The joint vectors (N, nq - 7) in ``robot.joint_names`` order (the plan's
        ``trajectory``), rad."""
        return self.configurations()[:, 7:]

    def max_joint_step(self) -> float:
        """The largest change of any joint between consecutive postures, rad."""
        joints = self.joints()
        return float(np.abs(np.diff(joints, axis=0)).max()) if len(joints) > 1 else 0.0

    def reversed(self) -> PostureSequence:
        """The same postures, last to first."""
        return PostureSequence(self.q[::-1], self.method)

    def then(self, other: PostureSequence) -> PostureSequence:
        """This sequence followed by ``other``, which must begin at this one's last posture
        (that posture is kept once)."""
        if not np.allclose(self.q[-1], other.q[0], atol=1e-9):
            raise ValueError("the next sequence does not begin where this one ends")
        return PostureSequence(self.q + other.q[1:], f"{self.method}+{other.method}")


# --- checking a posture ----------------------------------------------------------------------

class PostureChecker:
    """The checks of :func:`posture_fault` at one stance, its soles and support polygon
    computed once (for checking many postures).

    Attributes: robot, stance, valid, settings as given; nominal: the nominal configuration
    at the stance; soles: sole frame name -> its stance pose; polygon: the support polygon
    (N, 2), m; lower, upper: the joint limits.
    """

    def __init__(self, robot: PinocchioRobot, stance: Pose2D, valid: Valid | None = None,
                 settings: MotionSettings = MotionSettings()):
        self.robot = robot
        self.stance = stance
        self.valid = valid
        self.settings = settings
        self.nominal = robot.nominal_configuration(stance.as_tuple())
        self.soles = MappingProxyType({robot.sole_frame(side): pose for side, pose in
                                       robot.foot_sole_poses(self.nominal).items()})
        self.polygon = robot.support_polygon(self.nominal)
        self.lower, self.upper = robot.joint_limits()

    def fault(self, q: np.ndarray) -> PostureFault | None:
        """Why configuration ``q`` is not acceptable, or None (see :func:`posture_fault`)."""
        robot, settings = self.robot, self.settings
        q = np.asarray(q, dtype=float)
        if q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
            return PostureFault(Failure.NO_CANDIDATE, f"not a configuration of {robot.nq} "
                                f"finite numbers (shape {q.shape})")
        if abs(float(np.linalg.norm(q[3:7])) - 1.0) > 1e-6:
            return PostureFault(Failure.NO_CANDIDATE, "the base quaternion is not a unit one")
        joints = q[7:]
        outside = np.flatnonzero((joints < self.lower - 1e-9) | (joints > self.upper + 1e-9))
        if len(outside):
            k = int(outside[0])
            return PostureFault(Failure.JOINT_LIMIT, f"{robot.joint_names[k]} at "
                                f"{joints[k]:.3f} rad, limits [{self.lower[k]:.3f}, "
                                f"{self.upper[k]:.3f}]")
        for side, pose in robot.foot_sole_poses(q).items():
            target = self.soles[robot.sole_frame(side)]
            drift = float(np.linalg.norm(pose.translation - target.translation))
            relative = pose.rotation @ target.rotation.T
            tilt = math.acos(max(-1.0, min(1.0, (float(np.trace(relative)) - 1.0) / 2.0)))
            if drift > settings.foot_tolerance or tilt > settings.foot_tilt:
                return PostureFault(Failure.UNBALANCED, f"{side} sole {drift * 1000:.1f} mm and "
                                    f"{tilt * 1000:.1f} mrad off the stance")
        margin = polygon_margin(self.polygon, robot.com(q)[:2])
        if margin < settings.min_margin:
            return PostureFault(Failure.UNBALANCED, f"CoM {margin * 100:.1f} cm inside the "
                                f"support polygon, {settings.min_margin * 100:.1f} cm needed")
        if self.valid is not None and not self.valid(q):
            return PostureFault(Failure.COLLISION, "in collision")
        return None


def posture_fault(robot: PinocchioRobot, q: np.ndarray, stance: Pose2D, valid: Valid | None = None,
                  settings: MotionSettings = MotionSettings()) -> PostureFault | None:
    """Why configuration ``q`` is not an acceptable posture at ``stance``, or None if it is.

    Checked in this order: a unit-quaternion configuration of the right length; every joint
    within its limits; both soles within ``settings.foot_tolerance`` (m) and
    ``settings.foot_tilt`` (rad) of where the nominal posture at the stance puts them; the
    CoM at least ``settings.min_margin`` (m) inside their support polygon; ``valid(q)``.
    """
    return PostureChecker(robot, stance, valid, settings).fault(q)


def check_posture(robot: PinocchioRobot, q: np.ndarray, stance: Pose2D, valid: Valid | None = None,
                  settings: MotionSettings = MotionSettings()) -> str | None:
    """:func:`posture_fault` as a message (``"unbalanced: CoM 1.2 cm inside ..."``), or None."""
    fault = posture_fault(robot, q, stance, valid, settings)
    return None if fault is None else str(fault)


# --- the planning coordinates and the projection ---------------------------------------------

class _MotionSpace:
    """Planning coordinates between two postures at a stance, their projection and check."""

    def __init__(self, checker: PostureChecker, start: np.ndarray, goal: np.ndarray):
        robot = checker.robot
        self.checker, self.robot, self.start, self.goal = checker, robot, start, goal
        legs = supporting_joints(robot, list(checker.soles))
        hands = supporting_joints(robot, [robot.tool_frame(side) for side in SIDES])
        self.planned = np.setdiff1d(hands, legs) + 1                   # indices into q
        others = np.setdiff1d(np.arange(7, robot.nq), self.planned)    # legs, head, grippers
        self.scale = float(np.max(np.abs(goal[others] - start[others]), initial=0.0))
        self.blended = self.scale > 1e-6
        lower, upper = robot.joint_limits()
        k = self.planned - 7
        # The box of x: the limits, widened by the checks' tolerance (the ends may touch them).
        self.lower = np.concatenate([lower[k], [0.0] if self.blended else []]) - 1e-9
        self.upper = np.concatenate([upper[k], [self.scale] if self.blended else []]) + 1e-9
        variables = np.concatenate([np.arange(6), legs])
        self.problem = IkProblem((), checker.soles, checker.polygon, start, variables, legs,
                                 problem_structure(robot, variables, (), list(checker.soles)))
        self._workspace = QpWorkspace()  # one clarabel solver, updated for every projection
        self.x_start, self.x_goal = self.coordinates(start, 0.0), self.coordinates(goal, 1.0)
        self._cache: dict[bytes, tuple[np.ndarray | None, PostureFault | None]] = {}

    def coordinates(self, q: np.ndarray, s: float) -> np.ndarray:
        x = q[self.planned]
        return np.concatenate([x, [s * self.scale]]) if self.blended else x.copy()

    def seed(self, x: np.ndarray) -> np.ndarray:
        """The blend of start and goal at ``s`` with the planned joints at ``x``."""
        s = float(x[-1]) / self.scale if self.blended else 0.0
        q = self.start + s * (self.goal - self.start)
        # Base orientation: spherical interpolation of the quaternions (x, y, z, w).
        a, b = self.start[3:7], self.goal[3:7]
        dot = float(a @ b)
        if dot < 0.0:
            b, dot = -b, -dot
        angle = math.acos(min(1.0, dot))
        if angle > 1e-9:
            q[3:7] = (math.sin((1 - s) * angle) * a + math.sin(s * angle) * b) / math.sin(angle)
        q[3:7] /= np.linalg.norm(q[3:7])
        q[self.planned] = x[:len(self.planned)]
        return q

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray | None, PostureFault | None]:
        """The projected posture of ``x`` and why it is not acceptable (None if it is)."""
        key = np.asarray(x, dtype=float).tobytes()
        found = self._cache.get(key)
        if found is None:
            found = self._evaluate(np.asarray(x, dtype=float))
            self._cache[key] = found
        return found

    def _evaluate(self, x: np.ndarray) -> tuple[np.ndarray | None, PostureFault | None]:
        if np.array_equal(x, self.x_start):
            return self.start, self.checker.fault(self.start)
        if np.array_equal(x, self.x_goal):
            return self.goal, self.checker.fault(self.goal)
        seed = self.seed(x)
        result = solve_ik(self.robot, self.problem.retargeted(nominal=seed), seed,
                          self.checker.settings.projection, self._workspace)
        if not result.success:
            return None, PostureFault(Failure.UNBALANCED, "no posture with the soles on the "
                                      f"stance and the CoM inside ({result.status})")
        return result.q, self.checker.fault(result.q)

    def valid(self, x: np.ndarray) -> bool:
        return self.evaluate(x)[1] is None


def joint_step(a: np.ndarray, b: np.ndarray) -> float:
    """The largest joint change (rad) between configurations ``a`` and ``b`` (nq each)."""
    return float(np.max(np.abs(b[7:] - a[7:])))


def _dense(space: _MotionSpace, waypoints: np.ndarray, max_step: float, deadline: float | None = None
           ) -> tuple[list[np.ndarray] | None, str]:
    """The checked postures of the polyline ``waypoints`` (in planning coordinates), or None
    and where and why it fails (``deadline``, the run's hard deadline as a
    ``time.perf_counter()`` value, passing counts as a failure)."""
    depth = space.checker.settings.refine_depth
    postures = [space.start]
    total = len(waypoints) - 1

    def bridge(xa: np.ndarray, qa: np.ndarray, xb: np.ndarray, qb: np.ndarray, left: int
               ) -> tuple[list[np.ndarray] | None, str]:
        if joint_step(qa, qb) <= max_step + 1e-12:
            return [qb], ""
        if left == 0:
            return None, f"joints jump by {joint_step(qa, qb):.3f} rad between neighbouring postures"
        xm = (xa + xb) / 2.0
        qm, fault = space.evaluate(xm)
        if fault is not None:
            return None, str(fault)
        first, why = bridge(xa, qa, xm, qm, left - 1)
        if first is None:
            return None, why
        second, why = bridge(xm, qm, xb, qb, left - 1)
        return (None, why) if second is None else (first + second, "")

    for i in range(total):
        xa = waypoints[i]
        for xb in interpolate_joints(waypoints[i], waypoints[i + 1], max_step):
            if deadline is not None and time.perf_counter() > deadline:
                return None, "time budget spent"
            qb, fault = space.evaluate(xb)
            where = f"segment {i + 1}/{total}" if total > 1 else "posture"
            if fault is not None:
                progress = _progress(waypoints[i], waypoints[i + 1], xb)
                return None, f"{where} at {progress:.0%}: {fault}"
            added, why = bridge(xa, postures[-1], xb, qb, depth)
            if added is None:
                return None, f"{where}: {why}"
            postures.extend(added)
            xa = xb
    return postures, ""


def _progress(a: np.ndarray, b: np.ndarray, x: np.ndarray) -> float:
    d = b - a
    return float((x - a) @ d / (d @ d)) if float(d @ d) > 0 else 1.0


# --- the planner -----------------------------------------------------------------------------

def plan_whole_body_motion(robot: PinocchioRobot, stance: Pose2D, start_q: np.ndarray,
                           goal_q: np.ndarray, *, valid: Valid | None = None,
                           rng: np.random.Generator, budget: Budget,
                           max_step_rad: float = MAX_STEP_RAD,
                           settings: MotionSettings = MotionSettings()
                           ) -> Outcome[PostureSequence]:
    """A posture sequence from ``start_q`` to ``goal_q`` (configurations, nq each) at
    ``stance``, or why there is none (see the module docstring for the method).

    Both ends must pass :func:`posture_fault`; the sequence begins and ends with them
    exactly. ``valid(q)`` is the caller's collision check of a configuration (None: no
    collision check). ``budget.time_s`` bounds the whole call (wall clock);
    ``budget.attempts`` the planning rounds after the straight line failed. ``rng`` is taken
    for the sampler protocol; RRT-Connect draws from OMPL's process-wide stream (seed it once
    with :func:`~envmanip_tamp.backends.ompl_planning.seed_ompl`), so with the same seed and
    the same calls before, the result is the same.

    Failures: the start's or goal's :class:`PostureFault` (``start posture: ...``);
    ``NO_PATH`` when the planner found no path within the budget or no path passed the dense
    check; ``BUDGET`` when the straight line failed and no time or round was left to plan.
    """
    del rng  # OMPL's stream, seeded once per process, is the planner's randomness
    if not max_step_rad > 0:
        raise ValueError("max_step_rad must be > 0")
    deadline = budget.deadline()
    checker = PostureChecker(robot, stance, valid, settings)
    start = np.array(start_q, dtype=float)
    goal = np.array(goal_q, dtype=float)
    for name, q in (("start", start), ("goal", goal)):
        fault = checker.fault(q)
        if fault is not None:
            return Outcome.fail(fault.failure, f"{name} posture: {fault.detail}")
    if np.array_equal(start, goal):
        return Outcome.success(PostureSequence.of([start], "straight"))
    space = _MotionSpace(checker, start, goal)
    postures, why = _dense(space, np.array([space.x_start, space.x_goal]), max_step_rad, budget.stop_at)
    if postures is not None:
        return Outcome.success(PostureSequence.of(postures, "straight"))
    reasons = [f"straight line: {why}"]
    rounds = 0
    while rounds < budget.attempts and time.perf_counter() < deadline:
        rounds += 1
        plan = plan_joint_path(space.valid, space.x_start, space.x_goal, space.lower, space.upper,
                               max_step=max_step_rad, time_limit_s=deadline - time.perf_counter(),
                               max_checks=settings.max_checks, range_=settings.range_rad,
                               simplify=settings.simplify)
        if not plan.exact:
            reasons.append(f"RRT-Connect: {plan.status} in {plan.plan_time_s:.2f} s "
                           f"({plan.checks} checks)")
            return Outcome.fail(Failure.NO_PATH, "; ".join(reasons))
        for path in (plan.path, plan.raw_path):
            postures, why = _dense(space, path, max_step_rad, budget.stop_at)
            if postures is not None:
                return Outcome.success(PostureSequence.of(postures, "rrtconnect"))
        reasons.append(f"RRT-Connect round {rounds}: its path fails the dense check, {why}")
    if rounds == 0:
        reasons.append("no time or planning round left")
        return Outcome.fail(Failure.BUDGET, "; ".join(reasons))
    return Outcome.fail(Failure.NO_PATH, "; ".join(reasons))


