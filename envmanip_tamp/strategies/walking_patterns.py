"""Walking patterns of a plan (issue 11; `docs/contract.md` section 3b).

With ``--walking pattern`` (the default for a robot whose description has a ``walking``
section) every walk a plan makes is walked on footsteps:

- during the search, :func:`footsteps_along` certifies each walk and each carrying walk the
  strategies keep (`envmanip_tamp.strategies.motion_steps`): footsteps along its base path
  (`envmanip_tamp.walking.footsteps.plan_footsteps`), every sole clear of the fixed geometry
  and of the objects where they stand, and, carrying, of the carried object. A walk without
  footsteps is a sampler failure (``footsteps``), and the strategies try something else. Each
  carry the displacement search accepts has its whole-body walking motion too
  (:func:`carry_walkable`), kept for the plan;
- for the plan found, :func:`add_walking_patterns` makes each walk and displace step's
  walking pattern (ZMP reference, preview control of the cart-table model,
  `envmanip_tamp.walking.pattern`) and whole-body walking motion
  (`envmanip_tamp.walking.motion`), from the posture the step before ends in to the one the
  step after begins with, so that the joint trajectory is continuous from step to step.
  A lifted object is a point mass at its centre in the base frame; pushing is quasi-static
  (no load). A pattern whose ZMP leaves the support polygon's margin or a motion that fails
  its checks leaves the plan on its base paths (`envmanip_tamp.planner.solve` warns), never a
  plan with a gap; with ``--cost time``, which needs the patterns, the run fails.

Units: m, rad, s.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from envmanip_tamp.plan.model import DisplaceStep, Step, WalkStep
from envmanip_tamp.plan.walking_fields import FootstepRecord, StepWalking, WalkingSummary, motion_time
from envmanip_tamp.samplers.base import Failure, Outcome, past
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.walking_modes import PATTERN
from envmanip_tamp.walking.footstep_check import carried_clear
from envmanip_tamp.walking.footsteps import FootstepFailure, FootstepPlan, plan_footsteps
from envmanip_tamp.walking.pattern import HeldMass, walking_pattern
from envmanip_tamp.walking.steps import Collides, carrying, obstacle_test
from envmanip_tamp.walking.zmp import ZMP_MARGIN, walking_start
from envmanip_tamp.world.se2 import Pose2D, relative
from envmanip_tamp.world.walking_params import WalkingParameters

log = logging.getLogger(__name__)

SOLE_REACH = 0.45
"""How far (m) a sole may land from the base path (the widest lateral repair plus the sole's
half diagonal, with room to spare): obstacles farther from the path's box are not tested."""


def lifted(ctx: PlanningContext, name: str) -> bool:
    """Whether ``name`` is lifted (its mass then loads the walking pattern) rather than pushed."""
    return ctx.scene.movable_named(name).type.manipulation == "lift"


def sole_test(ctx: PlanningContext, path: np.ndarray, ignore: Sequence[str] = ()) -> Collides:
    """A sole footprint's collision test along ``path`` ((N, 3) x, y, yaw): the fixed
    geometry and the objects where they stand now (``ignore`` left out), and the floor's
    bounds (`envmanip_tamp.walking.steps.obstacle_test`); only obstacles within `SOLE_REACH` of
    the path's bounding box are kept."""
    lo = path[:, :2].min(axis=0) - SOLE_REACH
    hi = path[:, :2].max(axis=0) + SOLE_REACH
    near = []
    for footprint in ctx.walking.obstacle_footprints(ignore=tuple(ignore)):
        x0, y0, x1, y1 = footprint.bounds()
        if x1 >= lo[0] and x0 <= hi[0] and y1 >= lo[1] and y0 <= hi[1]:
            near.append(footprint)
    return obstacle_test(near, ctx.scene.bounds)


def footsteps_along(ctx: PlanningContext, path: np.ndarray, *, ignore: Sequence[str] = (),
                    carried: tuple[str, Pose2D] | None = None) -> Outcome[FootstepPlan]:
    """The footsteps of walking ``path`` ((N, 3) x, y, yaw) from the stance at its first
    pose to the stance at its last; ``carried``: the held object's name and its pose in the
    base frame (its soles must clear it; it is left out of the scene's obstacles; the steps
    are shorter, `envmanip_tamp.walking.steps.carrying`)."""
    params = _params(ctx) if carried is None else carrying(_params(ctx))
    path = np.asarray(path, dtype=float)
    skip = tuple(ignore) + ((carried[0],) if carried is not None else ())
    result = plan_footsteps(path, params, sole_test(ctx, path, skip))
    if isinstance(result, FootstepFailure):
        return Outcome.fail(Failure.COLLISION, f"no footsteps along the walk: {result.reason} "
                                               f"near ({result.at.x:.2f}, {result.at.y:.2f})")
    if carried is not None:
        name, grip = carried
        bad = carried_clear(result.footsteps, params, ctx.scene.movable_named(name).type.shape, grip)
        if bad is not None:
            return Outcome.fail(Failure.COLLISION, f"no footsteps along the carry: {bad}")
    return Outcome.success(result)


def certify_footsteps(ctx: PlanningContext, path: np.ndarray, *, ignore: Sequence[str] = (),
                      carried: tuple[str, Pose2D] | None = None) -> Outcome[FootstepPlan] | None:
    """`footsteps_along`, counted as the ``footsteps`` sampler, when the run plans walking
    patterns; None when it does not (nothing to certify)."""
    if ctx.walking_mode != PATTERN:
        return None
    return ctx.stats.call("footsteps", footsteps_along, ctx, path, ignore=ignore, carried=carried)


def _params(ctx: PlanningContext) -> WalkingParameters:
    params = ctx.scene.robot.walking
    if params is None:  # the command line refuses --walking pattern for such a robot
        raise ValueError(f"robot {ctx.scene.robot.name!r} has no walking parameters")
    return params


@dataclass(frozen=True, slots=True)
class WalkedPlan:
    """A plan's steps with their walking fields, and what they add up to: ``footsteps``
    (count), ``walking_time_s`` (s, the walks' patterns) and ``execution_time_s`` (s, the
    walks plus the other steps' motions at `MANIPULATION_JOINT_SPEED`)."""

    steps: tuple[Step, ...]
    summary: WalkingSummary
    footsteps: int
    walking_time_s: float
    execution_time_s: float


@dataclass(frozen=True, slots=True)
class WalkVariant:
    """One way of walking a step from the posture before it into the one after it: through
    standing transitions into and out of a walking posture over the feet's midpoint
    (``transitions``), or straight from and into those postures (the pattern then starts
    and ends at their CoM); and whether the waist keeps the start posture's lean
    (``hold_lean``, as a carrying walk holds what it grasped) or walks upright."""

    transitions: bool
    hold_lean: bool


WALK_VARIANTS = (WalkVariant(True, False), WalkVariant(False, False))
"""The variants tried in turn for a walk with free hands."""
CARRY_VARIANTS = (WalkVariant(True, True), WalkVariant(False, True), WalkVariant(True, False))
"""The variants tried in turn for a carrying walk: leaning as it grasped (the object kept where
the hands held it), first through the feet's midpoint, then from the posture's own CoM; then
straightening up in the standing transitions."""


def add_walking_patterns(ctx: PlanningContext, steps: Sequence[Step],
                         deadline: float | None = None) -> Outcome[WalkedPlan]:
    """``steps`` (a solved plan's, in order) with the walking pattern and the whole-body
    walking motion of each walk and displace step (see the module docstring); a failure
    names the step and why, or the time limit."""
    params = _params(ctx)
    firsts, lasts = _boundary_postures(steps, ctx.robot.nominal_configuration()[7:])
    out: list[Step] = []
    footsteps = 0
    walking_time = execution = 0.0
    with ctx.collision.saved():
        for obj in ctx.scene.movable:
            ctx.collision.set_object_pose(obj.name, obj.pose)
        for i, step in enumerate(steps):
            if not isinstance(step, (WalkStep, DisplaceStep)):
                execution += motion_time(getattr(step, "trajectory", ()))
                out.append(step)
                continue
            if past(deadline):
                return Outcome.fail(Failure.BUDGET, f"time limit: before the walking pattern of step {i}")
            known = ctx.walked.get((step.object, step.path)) if isinstance(step, DisplaceStep) else None
            if known is not None and np.allclose(known.trajectory[0], firsts[i], atol=1e-9):
                walked = Outcome.success(replace(step, trajectory=known.trajectory, walking=known.walking))
            else:
                walked = _walk_step(ctx, params, step, firsts[i], lasts[i])
            if not walked.ok:
                return Outcome.fail(walked.failure, f"step {i} ({step.action}): {walked.detail}")
            out.append(walked.value)
            footsteps += len(walked.value.walking.footsteps)
            walking_time += walked.value.walking.duration
            execution += walked.value.walking.duration
            if isinstance(step, DisplaceStep):
                ctx.collision.set_object_pose(step.object, Pose2D(*step.to_pose))
    summary = WalkingSummary(params.sole, _period(out), params.com_height)
    return Outcome.success(WalkedPlan(tuple(out), summary, footsteps, walking_time, execution))


def carry_walkable(ctx: PlanningContext, name: str, source: Pose2D, held: np.ndarray,
                   robot_path: Sequence[Pose2D], object_path: Sequence[Pose2D]) -> bool:
    """Whether the robot holding ``name`` (which stood at ``source``) in the configuration
    ``held`` walks the carry ``robot_path`` (the object along ``object_path``): its footsteps,
    walking pattern and whole-body walking motion (`_walk_step`, the held posture at both ends,
    the scene as it stands now). The displacement search asks it last, of a carry that passed
    every other test: a swaying, stepping robot needs more room than its rigid holding posture
    along the base path, and a plan whose walking motion fails would fall back to base paths.
    A motion found is kept in ``ctx.walked`` for the plan's walking patterns."""
    joints = np.asarray(held, dtype=float)[7:]
    path = tuple(p.as_tuple() for p in robot_path)
    step = DisplaceStep("(displace)", name, source.as_tuple(), object_path[-1].as_tuple(), path,
                        tuple(p.as_tuple() for p in object_path), (tuple(joints),))
    walked = _walk_step(ctx, _params(ctx), step, joints, joints)
    if not walked.ok:
        log.debug("carrying %s: %s", name, walked.detail)
        return False
    ctx.walked[(name, path)] = walked.value
    return True


def _walk_step(ctx: PlanningContext, params: WalkingParameters, step: WalkStep | DisplaceStep,
               first: np.ndarray, last: np.ndarray) -> Outcome[WalkStep | DisplaceStep]:
    """``step`` with its walking fields and trajectory, from joint vector ``first`` into
    ``last``: its footsteps, then each variant (`WALK_VARIANTS`, `CARRY_VARIANTS`) in turn
    until one's pattern keeps the ZMP margin and its whole-body motion passes its checks."""
    from envmanip_tamp.walking.motion import standing_configuration

    robot = ctx.robot
    carried, load, holding = None, None, None
    if isinstance(step, DisplaceStep):
        ungrip = relative(Pose2D(*step.path[0]), Pose2D(*step.object_path[0]))
        carried = (step.object, ungrip)
        holding = {n: float(v) for n, v in zip(robot.joint_names, first, strict=True) if n in _upper_body(robot)}
        if lifted(ctx, step.object):
            obj = ctx.scene.movable_named(step.object)
            load = HeldMass(float(obj.mass), (ungrip.x, ungrip.y, obj.type.shape.height / 2.0), robot.total_mass())
    found = ctx.stats.call("footsteps", footsteps_along, ctx, np.asarray(step.path, dtype=float), carried=carried)
    if not found.ok:
        return Outcome.fail(found.failure, found.detail)
    walk_params = carrying(params) if carried is not None else params
    start = standing_configuration(robot, first, found.value.start)
    end = standing_configuration(robot, last, found.value.stance)
    handled = (step.object,) if carried is not None else ()

    def collides(q: np.ndarray) -> bool:
        hits, pairs = ctx.collision.robot_contacts(q, ignore=handled)  # one forward kinematics
        if hits:
            log.debug("walking motion: %s", ", ".join(f"{link} touches {name}" for link, name in hits))
            return True
        if pairs:
            log.debug("walking motion: the robot collides with itself (%s)", ", ".join(f"{a}-{b}" for a, b in pairs))
            return True
        return False

    reasons = []
    for variant in CARRY_VARIANTS if carried is not None else WALK_VARIANTS:
        made = _walk_variant(robot, walk_params, found.value, variant, load, holding, start, end, collides)
        if isinstance(made, str):
            reasons.append(f"{variant}: {made}")
            continue
        q, walking = made
        return Outcome.success(replace(step, trajectory=tuple(map(tuple, q)), walking=walking))
    log.debug("no walking motion: %s", "; ".join(reasons))
    return Outcome.fail(Failure.UNREACHABLE, "no walking motion: " + "; ".join(reasons))


def _walk_variant(robot, params: WalkingParameters, footsteps: FootstepPlan, variant: WalkVariant,
                  load: HeldMass | None, holding, start: np.ndarray, end: np.ndarray,
                  collides) -> tuple[np.ndarray, StepWalking] | str:
    """The joint trajectory and walking fields of one variant, or why it fails: the pattern
    (`walking_pattern`) and its whole-body motion (`walking_motion`), with the standing
    transitions (`standing_transition`) before and after it in the ``transitions`` variant."""
    from envmanip_tamp.walking.motion import MotionFailure, lean_of, standing_transition, walking_motion

    start_com, end_com = tuple(robot.com(start)[:2]), tuple(robot.com(end)[:2])
    through = variant.transitions
    if through and variant.hold_lean:  # at rest the least CoM shift from those postures
        start_com = walking_start(start_com, footsteps.start, params)
        end_com = walking_start(end_com, footsteps.stance, params)
    elif through:  # upright, over the feet's midpoint
        start_com, end_com = footsteps.start.midpoint(), footsteps.stance.midpoint()
    pattern = walking_pattern(footsteps.footsteps, footsteps.start, params, load=load,
                              start_com=start_com, end_com=end_com)
    if pattern.margin.margin < ZMP_MARGIN - 1e-9:
        return f"walking pattern: {pattern.margin.describe()} (at least {ZMP_MARGIN * 1000:.0f} mm needed)"
    motion = walking_motion(robot, footsteps, pattern, params, holding=holding, self_collides=collides,
                            seed=start, start=None if through else start, end=None if through else end,
                            lean=lean_of(start) if variant.hold_lean else None)
    if isinstance(motion, MotionFailure):
        return f"walking motion at t = {motion.t:.2f} s: {motion.reason}"
    dt = pattern.dt
    com = np.array(pattern.com)
    com[:, 3] = motion.com[:, 2]  # the pattern leaves the height to the whole-body motion
    zmp = np.array(pattern.zmp)
    q, lead = motion.q, 0.0
    if through:
        before = standing_transition(robot, start[7:], motion.q[0], footsteps.start.right, dt, collides=collides)
        if isinstance(before, MotionFailure):
            return f"standing transition into walking at t = {before.t:.2f} s: {before.reason}"
        after = standing_transition(robot, motion.q[-1], end[7:], footsteps.stance.right, dt, collides=collides)
        if isinstance(after, MotionFailure):
            return f"standing transition out of walking at t = {after.t:.2f} s: {after.reason}"
        tail_q = np.vstack([after.q[1:], end[None, 7:]])  # after.q[0] is the motion's last sample
        tail_com = np.vstack([after.com[1:], robot.com(end)[None, :]])
        q = np.vstack([before.q, motion.q, tail_q])
        com = np.vstack([np.column_stack([np.zeros(len(before.q)), before.com]), com,
                         np.column_stack([np.zeros(len(tail_q)), tail_com])])
        zmp = np.vstack([np.column_stack([np.zeros(len(before.q)), before.com[:, :2]]), zmp,
                         np.column_stack([np.zeros(len(tail_q)), tail_com[:, :2]])])
        lead = before.duration
    times = np.arange(len(q)) * dt
    com[:, 0] = zmp[:, 0] = times
    steps = tuple(FootstepRecord(f.side, f.pose.as_tuple(), round(f.t + lead, 9)) for f in footsteps.footsteps)
    return q, StepWalking(dt, steps, tuple(map(tuple, zmp)), tuple(map(tuple, com)))


def _period(steps: Sequence[Step]) -> float:
    periods = {s.walking.dt for s in steps if isinstance(s, (WalkStep, DisplaceStep)) and s.walking is not None}
    if len(periods) > 1:  # pragma: no cover - walking_pattern uses one period
        raise ValueError(f"walking patterns of different periods {sorted(periods)}")
    return periods.pop() if periods else 0.05


def _boundary_postures(steps: Sequence[Step], nominal: np.ndarray) -> tuple[dict[int, np.ndarray],
                                                                             dict[int, np.ndarray]]:
    """For each walk and displace step, the joint vector it must begin with (the last one of
    the latest earlier step with a trajectory; the nominal posture at the plan's start) and
    the one it must end with (the first one of the next step with a trajectory; the nominal
    posture at the plan's end). A displace step holds its posture: both are its own."""
    firsts: dict[int, np.ndarray] = {}
    lasts: dict[int, np.ndarray] = {}
    previous = np.asarray(nominal, dtype=float)
    for i, step in enumerate(steps):
        if isinstance(step, DisplaceStep):
            firsts[i] = lasts[i] = np.asarray(step.trajectory[0], dtype=float)
            previous = lasts[i]
        elif isinstance(step, WalkStep):
            firsts[i] = previous
        elif getattr(step, "trajectory", ()):
            previous = np.asarray(step.trajectory[-1], dtype=float)
    following = np.asarray(nominal, dtype=float)
    for i in range(len(steps) - 1, -1, -1):
        step = steps[i]
        if isinstance(step, WalkStep):
            lasts[i] = following
        elif getattr(step, "trajectory", ()):
            following = np.asarray(step.trajectory[0], dtype=float)
    return firsts, lasts


def _upper_body(robot) -> frozenset[str]:
    """The joints a carrying walk holds: every joint that moves no sole."""
    from envmanip_tamp.backends.whole_body_ik import supporting_joints

    legs = {robot.joint_names[v - 6] for v in supporting_joints(robot, [robot.sole_frame("left"),
                                                                       robot.sole_frame("right")])}
    return frozenset(n for n in robot.joint_names if n not in legs)
