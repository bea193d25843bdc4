"""The phases of a displacement at one stance, as whole-body posture sequences.

- :func:`reach_motion`: from the nominal (or a given) posture to the pre-grasp posture, the
  hands ``PRE_GRASP_DISTANCE`` back along their approach, by
  :func:`~envmanip_tamp.samplers.whole_body_motion.plan_whole_body_motion`; then the hands
  in straight lines onto the grasp points.
- :func:`lift_motion`: from the grasp, the hands rise ``LIFT_HEIGHT`` in straight lines with
  the object (:class:`HeldObject` tells the caller's collision check where it is). Reversed,
  it puts the object down at the destination stance.
- :func:`release_motion`: the hands back off to the pre-grasp posture, then the robot returns
  to the nominal posture.

Holding while the object moves (walking with a lifted object, pushing) keeps the last posture
of the reach or the lift. Straight hand motions (:func:`cartesian_motion`) solve each waypoint
with the whole-body IK from the previous posture and check it with
:class:`~envmanip_tamp.samplers.whole_body_motion.PostureChecker`. Every sequence meets the
guarantees of :mod:`envmanip_tamp.samplers.whole_body_motion` (limits, balance, soles on the
stance, ``valid``, at most ``max_step_rad`` per joint between neighbours). Units: m, rad, s.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.backends.whole_body_ik import QpWorkspace, solve_ik, standing_problem
from envmanip_tamp.samplers.base import Budget, Failure, Outcome
from envmanip_tamp.samplers.whole_body_ik import HandWorldTarget, Posture, hand_tasks
from envmanip_tamp.samplers.whole_body_motion import (
    MAX_STEP_RAD,
    MotionSettings,
    PostureChecker,
    PostureFault,
    PostureSequence,
    Valid,
    joint_step,
    plan_whole_body_motion,
)
from envmanip_tamp.world.shapes import Pose2D

__all__ = [
    "LIFT_HEIGHT", "PRE_GRASP_DISTANCE", "HeldObject", "cartesian_motion", "lift_motion",
    "reach_motion", "release_motion",
]

PRE_GRASP_DISTANCE = 0.08
"""How far (m) the hands stand back from the grasp points, along the approach, before grasping."""
LIFT_HEIGHT = 0.10
"""How high (m) a lift-mode object is raised off the floor."""


@dataclass(frozen=True, slots=True)
class HeldObject:
    """An object carried by the hands that grasp it.

    It keeps its orientation and moves with the mean of the holding hands' grasp centres
    (the straight hand motions of :func:`cartesian_motion` translate the hands, keeping
    their approach directions). hands: the holding hands. offset: the object frame's origin
    minus that mean at the grasp, world, m. quaternion: the object frame's orientation
    (x, y, z, w).
    """

    hands: tuple[str, ...]
    offset: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]

    @classmethod
    def grasped(cls, robot: PinocchioRobot, q: np.ndarray, hands: Sequence[str],
                position: Sequence[float], yaw: float = 0.0) -> HeldObject:
        """The object whose frame is at ``position`` (world, m), turned by ``yaw`` (rad) about
        z, held by ``hands`` of the robot at configuration ``q``."""
        if not hands:
            raise ValueError("an object is held by at least one hand")
        centre = _hand_centre(robot, q, hands)
        offset = np.asarray(position, dtype=float) - centre
        return cls(tuple(hands), tuple(float(v) for v in offset),
                   (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)))

    def pose(self, robot: PinocchioRobot, q: np.ndarray
             ) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """Where the object frame is when the robot is at ``q``: world position (m) and unit
        quaternion (x, y, z, w), as ``FclCollisionWorld.set_object_transform`` takes them."""
        position = _hand_centre(robot, q, self.hands) + np.asarray(self.offset)
        return tuple(float(v) for v in position), self.quaternion


def _hand_centre(robot: PinocchioRobot, q: np.ndarray, hands: Sequence[str]) -> np.ndarray:
    poses = robot.hand_poses(np.asarray(q, dtype=float))
    return np.mean([poses[hand].translation for hand in hands], axis=0)


# --- straight hand motions -------------------------------------------------------------------

def cartesian_motion(robot: PinocchioRobot, stance: Pose2D, start_q: np.ndarray,
                     targets: Sequence[HandWorldTarget],
                     displacement: Mapping[str, Sequence[float]], *, valid: Valid | None = None,
                     budget: Budget, max_step_rad: float = MAX_STEP_RAD,
                     settings: MotionSettings = MotionSettings()) -> Outcome[PostureSequence]:
    """The hands moving in straight lines from ``targets`` (where ``start_q`` holds them) by
    ``displacement`` (hand -> world vector, m; a hand left out stays), approach directions
    kept.

    Waypoints ``settings.cartesian_step`` (m) apart are solved by the whole-body IK, each
    from the previous posture, and checked; neighbours whose joints differ by more than
    ``max_step_rad`` are bisected. The sequence begins with ``start_q`` exactly.
    """
    deadline = budget.deadline()
    checker = PostureChecker(robot, stance, valid, settings)
    start = np.array(start_q, dtype=float)
    fault = checker.fault(start)
    if fault is not None:
        return Outcome.fail(fault.failure, f"start posture: {fault.detail}")
    unknown = set(displacement) - {t.hand for t in targets}
    if unknown:
        raise ValueError(f"displacement of hands without a target: {', '.join(sorted(unknown))}")
    moves = {t.hand: np.asarray(displacement.get(t.hand, (0.0, 0.0, 0.0)), dtype=float)
             for t in targets}
    length = max(float(np.linalg.norm(m)) for m in moves.values())
    n = max(1, math.ceil(length / settings.cartesian_step - 1e-9))

    base = standing_problem(robot, stance.as_tuple(), hand_tasks(robot, targets))
    workspace = QpWorkspace()  # every waypoint's QP has the same sparsity: one solver, updated

    def solve(t: float, seed: np.ndarray) -> tuple[np.ndarray | None, PostureFault | None]:
        """The posture with the hands ``t`` of the way, from ``seed``; a fault of None with no
        posture means the IK did not converge (a closer seed may help)."""
        moved = [HandWorldTarget(g.hand, tuple(np.asarray(g.position) + t * moves[g.hand]),
                                 g.approach) for g in targets]
        problem = base.retargeted(hands=hand_tasks(robot, moved))
        result = solve_ik(robot, problem, seed, settings.hand_ik, workspace)
        if not result.success:
            return None, None
        fault = checker.fault(result.q)
        return (None, fault) if fault is not None else (result.q, None)

    def bridge(ta: float, qa: np.ndarray, tb: float, left: int
               ) -> tuple[list[np.ndarray] | None, Failure, str]:
        if time.perf_counter() > deadline:
            return None, Failure.BUDGET, "time budget spent"
        qb, fault = solve(tb, qa)
        if fault is not None:
            return None, fault.failure, f"at {tb:.0%} of the hand motion: {fault.detail}"
        if qb is not None and joint_step(qa, qb) <= max_step_rad + 1e-12:
            return [qb], Failure.NO_PATH, ""
        if left == 0:
            if qb is None:
                return None, Failure.UNREACHABLE, f"IK failed at {tb:.0%} of the hand motion"
            return None, Failure.NO_PATH, (f"joints jump by {joint_step(qa, qb):.3f} rad at "
                                           f"{tb:.0%} of the hand motion")
        tm = (ta + tb) / 2.0
        first, failure, why = bridge(ta, qa, tm, left - 1)
        if first is None:
            return None, failure, why
        second, failure, why = bridge(tm, first[-1], tb, left - 1)
        return (None, failure, why) if second is None else (first + second, failure, "")

    postures = [start]
    for k in range(1, n + 1):
        added, failure, why = bridge((k - 1) / n, postures[-1], k / n, settings.refine_depth)
        if added is None:
            return Outcome.fail(failure, why)
        postures.extend(added)
    return Outcome.success(PostureSequence.of(postures, "cartesian"))


# --- the phases of a displacement ------------------------------------------------------------

def _grasp_configuration(grasp: Posture | np.ndarray) -> np.ndarray:
    return grasp.configuration() if isinstance(grasp, Posture) else np.array(grasp, dtype=float)


def _approach_back(robot: PinocchioRobot, q: np.ndarray, targets: Sequence[HandWorldTarget],
                   distance: float) -> dict[str, np.ndarray]:
    """Per hand, the displacement ``distance`` (m) back along its approach direction (the
    target's, or the tool's approach axis at ``q`` when the target leaves it free)."""
    poses = robot.hand_poses(q)
    moves = {}
    for target in targets:
        if target.approach is not None:
            direction = np.asarray(target.approach, dtype=float)
        else:
            axis = np.asarray(robot.description.hands[target.hand].approach, dtype=float)
            direction = poses[target.hand].rotation @ axis
        moves[target.hand] = -distance * direction / np.linalg.norm(direction)
    return moves


def _remaining(budget: Budget, deadline: float) -> Budget:
    return Budget(budget.attempts, max(0.0, deadline - time.perf_counter()), budget.stop_at)


def _back_off(robot: PinocchioRobot, stance: Pose2D, grasp: Posture | np.ndarray,
              targets: Sequence[HandWorldTarget], distance: float, valid: Valid | None, budget: Budget,
              max_step_rad: float, settings: MotionSettings) -> Outcome[PostureSequence]:
    """From the grasp, the hands back off ``distance`` m along their approach in straight lines
    (the pre-grasp motion of reaching, reversed, and the first part of releasing)."""
    grasp_q = _grasp_configuration(grasp)
    moves = _approach_back(robot, grasp_q, targets, distance)
    back = cartesian_motion(robot, stance, grasp_q, targets, moves, valid=valid, budget=budget,
                            max_step_rad=max_step_rad, settings=settings)
    if not back.ok:
        return Outcome.fail(back.failure, f"grasp -> pre-grasp: {back.detail}")
    return back


def reach_motion(robot: PinocchioRobot, stance: Pose2D, grasp: Posture | np.ndarray,
                 targets: Sequence[HandWorldTarget], *, valid: Valid | None = None,
                 rng: np.random.Generator, budget: Budget, start_q: np.ndarray | None = None,
                 pre_grasp_distance: float = PRE_GRASP_DISTANCE,
                 max_step_rad: float = MAX_STEP_RAD,
                 settings: MotionSettings = MotionSettings()) -> Outcome[PostureSequence]:
    """From ``start_q`` (default: the nominal posture at ``stance``) to the pre-grasp posture
    (hands ``pre_grasp_distance`` m back along their approach) and in straight hand lines to
    ``grasp`` (a posture of :func:`~envmanip_tamp.samplers.whole_body_ik.solve_grasp_posture`
    for ``targets``, or its configuration). ``valid`` must accept the hands touching the
    grasped object at the grasp. The sequence ends with the grasp posture exactly."""
    deadline = budget.deadline()
    back = _back_off(robot, stance, grasp, targets, pre_grasp_distance, valid, budget, max_step_rad, settings)
    if not back.ok:
        return back
    approach = back.value.reversed()
    start = robot.nominal_configuration(stance.as_tuple()) if start_q is None else start_q
    to_pre = plan_whole_body_motion(robot, stance, start, np.array(approach.q[0]), valid=valid,
                                    rng=rng, budget=_remaining(budget, deadline),
                                    max_step_rad=max_step_rad, settings=settings)
    if not to_pre.ok:
        return Outcome.fail(to_pre.failure, f"start -> pre-grasp: {to_pre.detail}")
    return Outcome.success(to_pre.value.then(approach))


def lift_motion(robot: PinocchioRobot, stance: Pose2D, grasp: Posture | np.ndarray,
                targets: Sequence[HandWorldTarget], *, valid: Valid | None = None,
                rng: np.random.Generator, budget: Budget, height: float = LIFT_HEIGHT,
                max_step_rad: float = MAX_STEP_RAD,
                settings: MotionSettings = MotionSettings()) -> Outcome[PostureSequence]:
    """From ``grasp`` the hands rise ``height`` m in straight lines, holding the object.

    ``valid(q)`` must place the carried object where the hands hold it at ``q`` (see
    :class:`HeldObject`) and check it too. Reversed, the sequence puts the object down.
    ``rng`` is taken for the sampler protocol (the motion has no random choice)."""
    del rng
    moves = {target.hand: (0.0, 0.0, float(height)) for target in targets}
    outcome = cartesian_motion(robot, stance, _grasp_configuration(grasp), targets, moves,
                               valid=valid, budget=budget, max_step_rad=max_step_rad,
                               settings=settings)
    if not outcome.ok:
        return Outcome.fail(outcome.failure, f"lift: {outcome.detail}")
    return outcome


def release_motion(robot: PinocchioRobot, stance: Pose2D, grasp: Posture | np.ndarray,
                   targets: Sequence[HandWorldTarget], *, valid: Valid | None = None,
                   rng: np.random.Generator, budget: Budget, end_q: np.ndarray | None = None,
                   pre_grasp_distance: float = PRE_GRASP_DISTANCE,
                   max_step_rad: float = MAX_STEP_RAD,
                   settings: MotionSettings = MotionSettings()) -> Outcome[PostureSequence]:
    """From ``grasp`` the hands back off ``pre_grasp_distance`` m along their approach in
    straight lines, then the robot returns to ``end_q`` (default: the nominal posture at
    ``stance``). The sequence begins with the grasp posture exactly."""
    deadline = budget.deadline()
    back = _back_off(robot, stance, grasp, targets, pre_grasp_distance, valid, budget, max_step_rad, settings)
    if not back.ok:
        return back
    end = robot.nominal_configuration(stance.as_tuple()) if end_q is None else end_q
    home = plan_whole_body_motion(robot, stance, np.array(back.value.q[-1]), end, valid=valid,
                                  rng=rng, budget=_remaining(budget, deadline),
                                  max_step_rad=max_step_rad, settings=settings)
    if not home.ok:
        return Outcome.fail(home.failure, f"pre-grasp -> end: {home.detail}")
    return Outcome.success(back.value.then(home.value))
