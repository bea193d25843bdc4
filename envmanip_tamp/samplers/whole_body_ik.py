"""The grasp-posture sampler: whole-body IK with both feet on the floor at a stance.

:func:`solve_grasp_posture` finds a standing posture of the robot with its soles where the
nominal posture puts them at the stance, each tasked hand on its grasp point (position within
5 mm, approach axis within 0.15 rad of the grasp's approach direction), the centre of mass at
least 2 cm inside the support polygon and every joint within its limits; then it asks the
caller's ``collides`` check (environment and self collision) about the result. It restarts
the IK from perturbed seeds until one works or the budget runs out.

Failure reasons (:class:`~envmanip_tamp.samplers.base.Failure`):

- ``UNREACHABLE``: no posture gets the hand there, even ignoring limits and balance.
- ``JOINT_LIMIT``: the target is reached, balanced, once the joint limits are relaxed.
- ``UNBALANCED``: the target is reached within the limits once balance is relaxed (the
  robot would have to lean its CoM out of the shrunk support polygon).
  (When only relaxing both helps, the constraint that bound the closest attempt is named.)
- ``COLLISION``: postures were found, but every one collides (``detail`` names what).

``detail`` says how far each hand stayed from its target. A stance is the base's floor pose
(x, y, yaw) as in :meth:`~envmanip_tamp.backends.pinocchio_robot.PinocchioRobot.configuration`.
After a standing location search, :func:`seed_from_area` gives a seed next to the answer
from the reachable-area map: the IK then converges in one or two steps.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.backends.whole_body_ik import (
    HandTask,
    IkResult,
    IkSettings,
    QpWorkspace,
    diagnose,
    solve_ik,
    standing_problem,
    supporting_joints,
)
from envmanip_tamp.samplers.base import Budget, Failure, Outcome
from envmanip_tamp.samplers.reach_map import ReachableArea, to_stance_frame
from envmanip_tamp.world.object_types import GraspSpec
from envmanip_tamp.world.robot import SIDES
from envmanip_tamp.world.shapes import Pose2D

SEED_NOISE = 0.3
"""Standard deviation (rad) of the joint perturbation of restart seeds."""

FAR = 0.05
"""A hand that stays this far (m) from its target with limits and balance relaxed is out of
reach: no restart is tried."""


@dataclass(frozen=True, slots=True)
class HandWorldTarget:
    """A hand's target in the world.

    hand: ``right`` or ``left``. position: the grasp point, world frame, m. approach: the
    direction (world, unit) in which the palm closes on the object, or ``None`` to leave the
    hand's orientation free.
    """

    hand: str
    position: tuple[float, float, float]
    approach: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.hand not in SIDES:
            raise ValueError(f"unknown hand {self.hand!r}; expected one of {', '.join(SIDES)}")
        object.__setattr__(self, "position", tuple(float(v) for v in self.position))
        if self.approach is not None:
            vector = np.asarray(self.approach, dtype=float)
            norm = float(np.linalg.norm(vector))
            if not norm > 1e-9:
                raise ValueError("approach must be a non-zero direction")
            object.__setattr__(self, "approach", tuple(float(v) for v in vector / norm))


@dataclass(frozen=True, slots=True)
class Posture:
    """A balanced whole-body posture that meets the hand targets.

    q: the configuration (pinocchio layout: base position, quaternion, joints), length nq.
    com_margin: CoM distance inside the support polygon, m. hand_errors: hand ->
    (position error m, approach angle error rad; 0 when the approach was free).
    """

    q: tuple[float, ...]
    com_margin: float
    hand_errors: Mapping[str, tuple[float, float]]

    def __hash__(self) -> int:
        return hash((self.q, self.com_margin))

    def configuration(self) -> np.ndarray:
        """``q`` as a new numpy array."""
        return np.array(self.q)


def grasp_targets(grasp: GraspSpec, object_pose: Pose2D, z: float = 0.0
                  ) -> tuple[HandWorldTarget, ...]:
    """The world targets of a grasp on an object whose frame stands at ``object_pose``.

    z: height (m) of the object frame's origin above the floor (0 for an object standing on
    it; the lift height for a carried one).
    """
    c, s = math.cos(object_pose.yaw), math.sin(object_pose.yaw)
    targets = []
    for hand in grasp.hands:
        px, py, pz = hand.position
        ax, ay, az = hand.approach
        targets.append(HandWorldTarget(
            hand.hand,
            (object_pose.x + c * px - s * py, object_pose.y + s * px + c * py, z + pz),
            (c * ax - s * ay, s * ax + c * ay, az),
        ))
    return tuple(targets)


def hand_tasks(robot: PinocchioRobot, targets: Sequence[HandWorldTarget]) -> tuple[HandTask, ...]:
    """The IK tasks of ``targets`` (one per hand; a hand given twice is an error)."""
    hands = [t.hand for t in targets]
    if len(set(hands)) != len(hands):
        raise ValueError(f"a hand is given more than one target: {hands}")
    return tuple(
        HandTask(robot.tool_frame(t.hand), t.position, t.approach,
                 robot.description.hands[t.hand].approach)
        for t in targets
    )


def seed_from_area(robot: PinocchioRobot, area: ReachableArea, stance: Pose2D,
                   targets: Sequence[HandWorldTarget]) -> np.ndarray | None:
    """A seed configuration (nq,) for :func:`solve_grasp_posture` from the postures the
    reachable-area map found, or ``None`` if the map has none for the first target.

    The first target's cell gives the whole posture; each further hand's own arm joints
    (those that move it and neither a sole nor the first hand) come from its cell. The
    posture is moved from the stance frame to ``stance``.
    """
    seed = None
    for target in targets:
        posture = area.posture(target.hand, to_stance_frame(target.position, stance))
        if posture is None:
            if seed is None:
                return None
            continue
        if seed is None:
            seed, first = posture, robot.tool_frame(target.hand)
            continue
        others = [robot.sole_frame(side) for side in SIDES] + [first]
        own = np.setdiff1d(supporting_joints(robot, [robot.tool_frame(target.hand)]),
                           supporting_joints(robot, others)) + 1
        seed[own] = posture[own]
    if seed is None:
        return None
    return _moved_to(seed, stance)


def _moved_to(q: np.ndarray, stance: Pose2D) -> np.ndarray:
    """A configuration given with the stance at the origin, placed at ``stance``."""
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    out = np.array(q, dtype=float)
    out[0] = stance.x + c * q[0] - s * q[1]
    out[1] = stance.y + s * q[0] + c * q[1]
    # Quaternion product (0, 0, sin(yaw/2), cos(yaw/2)) * (x, y, z, w).
    hz, hw = math.sin(stance.yaw / 2.0), math.cos(stance.yaw / 2.0)
    x, y, z, w = q[3:7]
    out[3:7] = (hw * x - hz * y, hw * y + hz * x, hw * z + hz * w, hw * w - hz * z)
    return out


def solve_grasp_posture(robot: PinocchioRobot, stance: Pose2D,
                        targets: Sequence[HandWorldTarget], *, rng: np.random.Generator,
                        budget: Budget,
                        collides: Callable[[np.ndarray], Sequence[str]] | None = None,
                        seed_q: np.ndarray | None = None,
                        settings: IkSettings = IkSettings()) -> Outcome[Posture]:
    """A balanced posture at ``stance`` with the hands on ``targets``, or why there is none.

    The first attempt starts from ``seed_q`` (a configuration, length nq) or the nominal
    posture at the stance; later ones from the nominal posture with the joints that move a
    tasked hand perturbed by ``rng`` (normal, ``SEED_NOISE`` rad). Joints that move neither a tasked hand
    nor a sole (head, grippers, an untasked arm) keep their values from the first seed.
    At most ``budget.attempts`` attempts; none is started after ``budget.time_s`` seconds
    (wall clock). Telling why it failed takes two more IK solves after the last attempt.
    ``collides(q)`` returns the names of what a configuration collides with (environment
    and self), empty if nothing: the caller decides what counts (the grasped object touching
    the hands should not). A posture it objects to is rejected and the search goes on.
    """
    deadline = budget.deadline()
    problem = standing_problem(robot, stance.as_tuple(), hand_tasks(robot, targets))
    nominal = problem.nominal
    lower, upper = robot.joint_limits()
    # Restarts perturb the joints that move a hand (not the legs: the soles stay put).
    moving = problem.variables[(problem.variables >= 6) & ~problem.leg_mask] + 1  # in q
    first = nominal if seed_q is None else np.asarray(seed_q, dtype=float)
    if first.shape != nominal.shape:
        raise ValueError(f"seed_q has shape {first.shape}, expected {nominal.shape}")
    best: IkResult | None = None
    collisions: list[str] = []
    geometric_checked = False
    workspace = QpWorkspace()  # the restarts' QPs share one sparsity pattern
    for attempt in range(max(1, budget.attempts)):
        if attempt > 0 and time.perf_counter() > deadline:
            break
        if attempt == 0:
            seed = first
        else:
            seed = first.copy()
            seed[:7] = nominal[:7]
            seed[moving] = np.clip(nominal[moving] + rng.normal(0.0, SEED_NOISE, len(moving)),
                                   lower[moving - 7], upper[moving - 7])
        result = solve_ik(robot, problem, seed, settings, workspace)
        if result.success:
            names = tuple(collides(result.q)) if collides is not None else ()
            if not names:
                return Outcome.success(_posture(robot, result, targets))
            collisions.extend(n for n in names if n not in collisions)
            continue
        if best is None or sum(result.position_errors) < sum(best.position_errors):
            best = result
        if not geometric_checked:
            # Out of reach even with limits and balance ignored: restarts cannot help.
            geometric_checked = True
            free = solve_ik(robot, problem, nominal,
                            replace(settings, enforce_limits=False, enforce_balance=False))
            if not free.success and max(free.position_errors) > FAR:
                return Outcome.fail(Failure.UNREACHABLE, _missed(best, targets))
    if collisions:
        return Outcome.fail(Failure.COLLISION, "collides with " + ", ".join(collisions))
    if best is None:  # not reached: an attempt either succeeds, collides or is the best
        return Outcome.fail(Failure.BUDGET, "no attempt")
    reason = Failure(diagnose(robot, problem, nominal, settings, best))
    return Outcome.fail(reason, _missed(best, targets))


def _missed(result: IkResult, targets: Sequence[HandWorldTarget]) -> str:
    parts = [f"{t.hand} hand {err * 1000:.0f} mm off" for t, err in
             zip(targets, result.position_errors)]
    parts.append(f"CoM margin {result.com_margin * 100:.1f} cm")
    return ", ".join(parts)


def _posture(robot: PinocchioRobot, result: IkResult,
             targets: Sequence[HandWorldTarget]) -> Posture:
    errors = {t.hand: (p, a) for t, p, a in
              zip(targets, result.position_errors, result.angle_errors)}
    return Posture(tuple(float(v) for v in result.q), robot.com_margin(result.q),
                   MappingProxyType(errors))
