"""Whole-body walking motion: the joint trajectory that walks a footstep plan on its pattern.

Issue 11, item 4. Every ``dt`` of a :class:`~envmanip_tamp.walking.pattern.WalkingPattern`
the robot's configuration is solved by the whole-body IK
(:func:`~envmanip_tamp.backends.whole_body_ik.solve_ik`) with

- both soles as equality constraints at their targets (:func:`sole_targets`): the support
  foot on its footstep, the swing foot on a swing trajectory from its previous footstep to
  the next over the single support, flat. Its x, y and yaw follow :func:`swing_profile`, a
  smooth trapezoid (velocity ramps of a raised cosine over the first and last
  :data:`SWING_RAMP` of the swing, constant between: zero velocity and acceleration at
  lift-off and landing); its height rises and falls by the same profile over each half
  of the swing, to ``swing_height`` at mid-swing. The flat middle keeps the peak joint speed
  low: with the cycloid of Kajita et al. (ICRA 2003) hrp2's knees and hips move up to
  0.16 rad per 0.05 s sample on 0.22 m steps, with this profile 0.09 (issue 11 allows 0.1);
- the CoM on the pattern's CoM in x and y as a cost
  (:class:`~envmanip_tamp.backends.ik_tasks.ComTask`); its height is left to the IK (the
  waist rises about 1.5 cm as the swing leg passes under it, sparing the swing knee; a
  CoM held at ``com_height`` makes the knees move up to 0.13 rad a sample). The
  cart-table model's ZMP moves by ``(x - p) z''/g``, a few mm for this oscillation.
  :attr:`WalkingIkSettings.track_height` holds it at the pattern's height instead;
- the waist upright, turned by the mean yaw of the two sole targets (a soft cost);
- the legs and the free flyer as the only variables: the chest, head, grippers and arms keep
  the nominal posture, or the holding posture of a carrying walk.

Each solve starts from the previous two samples extrapolated, so it takes one or two QP
steps. The motion is checked sample by sample: joint limits, at most
:data:`MAX_JOINT_STEP` per joint between samples, each sole within :data:`SOLE_TOLERANCE`
of its target, the CoM within :data:`COM_TOLERANCE` of the pattern, and the caller's
self-collision test. A motion failing any of these is a :class:`MotionFailure` (an expected
outcome for the caller to count), never a partial trajectory.

Units: m, rad, s. Configurations are pinocchio's (base position, quaternion x y z w, joints
in ``robot.joint_names`` order).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from envmanip_tamp.backends.ik_tasks import BaseOrientationTask, ComTask, level_pose
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.backends.whole_body_ik import (
    IkProblem,
    IkSettings,
    QpWorkspace,
    problem_structure,
    solve_ik,
    supporting_joints,
)
from envmanip_tamp.walking.footsteps import FootstepPlan
from envmanip_tamp.walking.pattern import WalkingPattern
from envmanip_tamp.walking.steps import SIDES, Feet, other, wrap
from envmanip_tamp.world.shapes import Pose2D
from envmanip_tamp.world.walking_params import WalkingParameters

SOLE_TOLERANCE = 0.005
"""Largest distance (m) of a sole from its target accepted in a walking motion (issue 11)."""

COM_TOLERANCE = 0.01
"""Largest distance (m) of the CoM from the pattern's accepted in a walking motion (issue 11)."""

MAX_JOINT_STEP = 0.1
"""Largest change (rad) of any joint between consecutive samples (issue 11)."""

STATIC_MARGIN = 0.019
"""Least distance (m) of the CoM inside the soles' support polygon in a standing transition
(the plan validator's ``MIN_MARGIN`` for every quasi-static posture)."""

QUASI_STATIC_ACCELERATION = 0.025
"""Largest CoM acceleration (m/s^2) of a standing transition: its ZMP (``c - z/g c''``) is
then within :data:`QUASI_STATIC_ZMP` of the CoM for a CoM up to 0.8 m high."""

QUASI_STATIC_ZMP = 0.002
"""How far (m) a quasi-static motion's ZMP may be from its CoM's floor projection."""

MIN_TRANSITION = 0.5
"""Shortest standing transition (s)."""

SWING_RAMP = 0.2
"""Fraction of the swing (or of each half of it, for the height) over which the swing
foot's velocity ramps up or down (:func:`swing_profile`)."""

_UNBOUNDED_FLOOR = np.array([[-1e4, -1e4], [1e4, -1e4], [1e4, 1e4], [-1e4, 1e4]])
"""The IK problem's support polygon (m): balance is the pattern's, not enforced by the IK, so
the polygon only feeds the reported ``com_margin``; a square of 20 km keeps it cheap."""

SelfCollides = Callable[[np.ndarray], bool]
"""``self_collides(q)``: True if configuration ``q`` (nq,) has two robot links in collision."""


WALKING_IK = IkSettings(sole_tolerance=1e-3, enforce_balance=False, max_iterations=6, damping=1e-3,
                        stall_iterations=2)
"""The IK loop of one sample: no balance polygon (the pattern balances the robot), soles
within 1 mm and 1 mrad, at most 6 QP steps, damped (1e-3 per rad^2 of step) so that a step
does not swing the legs through the null space of feet plus CoM, where a leg near straight
otherwise jumps by 0.1-0.2 rad between samples."""


@dataclass(frozen=True, slots=True)
class WalkingIkSettings:
    """How each sample is solved.

    ik: the IK loop's settings (no balance polygon: the pattern balances the robot; loose
    sole tolerance, m and rad). com_tolerance: the CoM distance (m) at which a sample's IK
    stops. com_weight: CoM cost per m^2. upright_weight: the waist orientation cost per
    rad^2. first_iterations: the budget of the first sample, solved to the end from its seed.
    track_height: also hold the CoM at the pattern's height (default: x and y only).
    """

    ik: IkSettings = WALKING_IK
    com_tolerance: float = 0.0005
    com_weight: float = 1.0
    upright_weight: float = 0.1
    first_iterations: int = 60
    track_height: bool = False


@dataclass(frozen=True, slots=True)
class SoleTargets:
    """Where the soles should be every sample: ``poses`` side -> (T, 4) rows
    [x, y, z, yaw] (m, rad; yaw unwrapped along the walk) of the sole centre, and
    ``support``: per sample ``"both"`` (double support) or the side of the support foot."""

    poses: Mapping[str, np.ndarray]
    support: tuple[str, ...]


@dataclass(frozen=True, slots=True, eq=False)
class WalkingMotion:
    """A whole-body walking motion, sampled every ``dt`` (s) at times ``t`` (T,).

    q: (T, n) joint positions (rad) in ``joint_names`` order. base: (T, 7) the free flyer
    (root link ``WAIST`` for hrp2): position x, y, z (m, world) and orientation quaternion
    qx, qy, qz, qw, as pinocchio's first seven configuration entries. soles: side -> (T, 4)
    achieved sole centre poses [x, y, z, yaw]; sole_targets: the targets
    (:class:`SoleTargets`). com: (T, 3) achieved CoM (m); com_targets: (T, 3), the
    pattern's. com_axes: how many CoM coordinates were tracked (2: x, y; 3: also z).
    iterations: (T,) IK steps each sample took. standing: (T,) True for the samples of a
    standing transition (their CoM is not the pattern's), or None.
    """

    dt: float
    t: np.ndarray
    joint_names: tuple[str, ...]
    q: np.ndarray
    base: np.ndarray
    soles: Mapping[str, np.ndarray]
    sole_targets: SoleTargets
    com: np.ndarray
    com_targets: np.ndarray
    com_axes: int
    iterations: np.ndarray = field(repr=False)
    standing: np.ndarray | None = field(default=None, repr=False)

    def configuration(self, k: int) -> np.ndarray:
        """The full configuration (nq,) of sample ``k``."""
        return np.concatenate([self.base[k], self.q[k]])

    def sole_errors(self) -> np.ndarray:
        """(T,) the larger of the two soles' position distances from their targets, m."""
        return np.max([np.linalg.norm(self.soles[s][:, :3] - self.sole_targets.poses[s][:, :3],
                                      axis=1) for s in SIDES], axis=0)

    def com_errors(self) -> np.ndarray:
        """(T,) distance of the CoM from the pattern's in the tracked coordinates, m."""
        axes = self.com_axes
        return np.linalg.norm(self.com[:, :axes] - self.com_targets[:, :axes], axis=1)


@dataclass(frozen=True, slots=True)
class MotionFailure:
    """No walking motion: ``reason`` says what failed, at time ``t`` (s) of sample ``sample``."""

    reason: str
    t: float
    sample: int


def sole_targets(plan: FootstepPlan, params: WalkingParameters, times: np.ndarray) -> SoleTargets:
    """The sole targets of walking ``plan`` at ``times`` (s from the walk's start).

    Footstep ``k`` swings during ``[t_k - single_support, t_k]`` (the support phases of
    :func:`~envmanip_tamp.walking.zmp.support_phases`); see the module docstring for the
    swing profile.
    """
    times = np.asarray(times, dtype=float)
    feet: Feet = plan.start
    poses = {side: np.tile([feet.of(side).x, feet.of(side).y, 0.0, feet.of(side).yaw],
                           (len(times), 1)) for side in SIDES}
    support = np.full(len(times), "both", dtype=object)
    yaw = {side: feet.of(side).yaw for side in SIDES}
    single = params.single_support
    for step in plan.footsteps:
        side, before = step.side, feet.of(step.side)
        start = np.array([before.x, before.y, 0.0, yaw[side]])
        yaw[side] += wrap(step.pose.yaw - yaw[side])
        end = np.array([step.pose.x, step.pose.y, 0.0, yaw[side]])
        lift = step.t - single
        swing = (times > lift + 1e-9) & (times < step.t - 1e-9)
        s = (times[swing] - lift) / single
        rows = start + swing_profile(s)[:, None] * (end - start)
        rows[:, 2] = params.swing_height * swing_profile(1.0 - np.abs(1.0 - 2.0 * s))
        poses[side][swing] = rows
        poses[side][times >= step.t - 1e-9] = end
        support[swing] = other(side)
        feet = feet.moved(side, step.pose)
    return SoleTargets(MappingProxyType(poses), tuple(support))


def swing_profile(s: np.ndarray, ramp: float = SWING_RAMP) -> np.ndarray:
    """A smooth trapezoid from 0 to 1 over ``s`` in [0, 1]: the velocity rises as a raised
    cosine over ``[0, ramp]``, is constant, and falls symmetrically over ``[1 - ramp, 1]``
    (velocity and acceleration 0 at both ends; ``ramp`` = 0.5 is the cycloid)."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    peak = 1.0 / (1.0 - ramp)

    def head(u: np.ndarray) -> np.ndarray:
        return peak * (u / 2.0 - ramp / (2.0 * math.pi) * np.sin(math.pi * u / ramp))

    return np.where(s < ramp, head(s),
                    np.where(s > 1.0 - ramp, 1.0 - head(1.0 - s), peak * (s - ramp / 2.0)))


def walking_motion(robot: PinocchioRobot, plan: FootstepPlan, pattern: WalkingPattern,
                   params: WalkingParameters, *, holding: Mapping[str, float] | None = None,
                   self_collides: SelfCollides | None = None,
                   settings: WalkingIkSettings = WalkingIkSettings(),
                   seed: np.ndarray | None = None, start: np.ndarray | None = None,
                   end: np.ndarray | None = None, lean: np.ndarray | None = None
                   ) -> WalkingMotion | MotionFailure:
    """The whole-body motion of walking ``plan`` on ``pattern`` (see the module docstring).

    holding: joint positions (rad) kept while walking, e.g. the arms' holding posture of a
    carried object (joints it leaves out keep the nominal posture; leg joints are the IK's
    and may not be held). self_collides: the self-collision test of every sample, or None
    not to check (the motion is then not certified self-collision free).
    seed: the configuration (pinocchio's, length nq) the first sample's IK starts from,
    solved to the end (default: the nominal posture with ``holding``). start, end:
    configurations the first and last samples are exactly (a plan's neighbouring steps'
    postures, see :func:`standing_configuration`; checked like every sample, so they must
    suit the pattern). lean: the waist's orientation less its yaw (3x3) to walk with, as a
    carrying walk keeps what it grasped (default upright).
    """
    times = pattern.com[:, 0]
    n = len(times)
    targets = sole_targets(plan, params, times)
    com_targets = pattern.com[:, 1:4]
    problem, default_seed = _problem(robot, targets, com_targets[0], holding, settings)
    seed = default_seed if seed is None else np.array(seed, dtype=float)
    lean = np.eye(3) if lean is None else np.asarray(lean, dtype=float)
    lower, upper = robot.joint_limits()
    workspace = QpWorkspace()
    sole_frames = {side: robot.sole_frame(side) for side in SIDES}
    configurations = np.empty((n, robot.nq))
    achieved = {side: np.empty((n, 4)) for side in SIDES}
    com = np.empty((n, 3))
    iterations = np.zeros(n, dtype=int)
    converged = replace(settings.ik, max_iterations=settings.first_iterations,
                        stall_iterations=settings.first_iterations)
    for k in range(n):
        poses = {side: targets.poses[side][k] for side in SIDES}
        target = tuple(com_targets[k, :len(problem.com.position)])
        sample = problem.retargeted(
            soles={sole_frames[side]: level_pose(p[:3], p[3]) for side, p in poses.items()},
            com=replace(problem.com, position=target),
            base_orientation=BaseOrientationTask(_yaw_matrix(_mean_yaw(poses["left"][3],
                                                                       poses["right"][3])) @ lean,
                                                 settings.upright_weight))
        if k >= 2:
            seed = _extrapolate(configurations[k - 2], configurations[k - 1])
        elif k == 1:
            seed = configurations[0]
        if k == 0 and start is not None:
            q, steps = np.array(start, dtype=float), 0
        elif k == n - 1 and end is not None:
            q, steps = np.array(end, dtype=float), 0
        elif k == 0:
            # solved to the end: the waist's orientation too, a cost the IK's own stopping
            # test would leave half done (the next samples would then turn it quickly)
            result = solve_ik(robot, replace(sample, com=replace(sample.com, tolerance=0.0)), seed, converged,
                              workspace)
            q, steps = result.q, result.iterations
        else:
            result = solve_ik(robot, sample, seed, settings.ik, workspace)
            q, steps = result.q, result.iterations
        configurations[k], iterations[k] = q, steps
        com[k] = robot.com(q)
        for side, pose in robot.foot_sole_poses(q).items():
            rotation = pose.rotation
            achieved[side][k] = (*pose.translation, poses[side][3]
                                 + wrap(math.atan2(rotation[1, 0], rotation[0, 0]) - poses[side][3]))
        failure = _check(robot, k, float(times[k]), configurations, lower, upper,
                         {side: achieved[side][k] - poses[side] for side in SIDES},
                         (com[k] - com_targets[k])[:len(problem.com.position)], self_collides)
        if failure is not None:
            return failure
    return WalkingMotion(dt=pattern.dt, t=times.copy(), joint_names=robot.joint_names,
                         q=configurations[:, 7:].copy(), base=configurations[:, :7].copy(),
                         soles=MappingProxyType(achieved), sole_targets=targets, com=com,
                         com_targets=com_targets.copy(), com_axes=len(problem.com.position),
                         iterations=iterations)


@dataclass(frozen=True, slots=True, eq=False)
class Transition:
    """A quasi-static standing motion between two postures on the same feet, every ``dt``
    (s): ``q`` (M, n) joint vectors (rad) from the first posture's up to, not including, the
    second's; ``com`` (M, 3) their CoM (m); ``duration`` = M x dt (s)."""

    dt: float
    q: np.ndarray
    com: np.ndarray

    @property
    def duration(self) -> float:
        return len(self.q) * self.dt


def standing_transition(robot: PinocchioRobot, joints_from: np.ndarray, joints_to: np.ndarray,
                        sole: Pose2D, dt: float, *, collides: SelfCollides | None = None
                        ) -> Transition | MotionFailure:
    """The robot standing with its right sole on ``sole`` moves from joint vector
    ``joints_from`` to ``joints_to`` (rad), slowly enough to be quasi-static: the joints
    interpolated by a smooth step over the shortest whole number of ``dt`` that keeps every
    joint within :data:`MAX_JOINT_STEP` a sample and the CoM's acceleration within
    :data:`QUASI_STATIC_ACCELERATION` (then its ZMP is within
    :data:`QUASI_STATIC_ZMP` of the CoM), at least :data:`MIN_TRANSITION` s. Every sample is
    checked: the left sole within :data:`SOLE_TOLERANCE` of where ``joints_from`` puts it, the
    CoM at least :data:`STATIC_MARGIN` inside the soles' polygon, ``collides``; then the CoM's
    acceleration."""
    a, b = np.asarray(joints_from, dtype=float), np.asarray(joints_to, dtype=float)
    lower, upper = robot.joint_limits()
    if np.any(a < lower - 1e-9) or np.any(a > upper + 1e-9) or np.any(b < lower - 1e-9) or np.any(b > upper + 1e-9):
        return MotionFailure("a transition's posture is beyond the joint limits", 0.0, 0)
    left = robot.foot_sole_poses(placed_on(robot, a, "right", sole))["left"].translation
    distance = float(np.linalg.norm(robot.com(placed_on(robot, b, "right", sole))[:2]
                                    - robot.com(placed_on(robot, a, "right", sole))[:2]))
    height = float(robot.com(placed_on(robot, a, "right", sole))[2])
    # a smooth step over T moves a point by d with peak acceleration 6 d / T^2
    quasi = math.sqrt(6.0 * max(distance, 1e-9) / QUASI_STATIC_ACCELERATION)
    joint = 1.5 * float(np.abs(b - a).max()) / MAX_JOINT_STEP * dt
    samples = max(1, math.ceil(max(MIN_TRANSITION, quasi, joint) / dt - 1e-9))
    for _ in range(3):
        rows = np.array([a + _smooth(j / samples) * (b - a) for j in range(samples)])
        coms = np.empty((samples, 3))
        for j, joints in enumerate(rows):
            q = placed_on(robot, joints, "right", sole)
            coms[j] = robot.com(q)
            t = j * dt
            drift = float(np.linalg.norm(robot.foot_sole_poses(q)["left"].translation - left))
            if drift > SOLE_TOLERANCE:
                return MotionFailure(f"standing, the left sole slides {drift * 1000:.1f} mm", t, j)
            margin = robot.com_margin(q)
            if margin < STATIC_MARGIN:
                return MotionFailure(f"standing, the CoM is {margin * 100:.1f} cm inside the support polygon "
                                     f"(at least {STATIC_MARGIN * 100:.1f} cm)", t, j)
            if collides is not None and collides(q):
                return MotionFailure("the robot collides (with itself or, if tested, the scene)", t, j)
        end_com = robot.com(placed_on(robot, b, "right", sole))
        path = np.vstack([coms[:1], coms, end_com[None, :]])[:, :2]
        acceleration = float(np.linalg.norm(path[2:] - 2.0 * path[1:-1] + path[:-2], axis=1).max()) / dt**2
        if acceleration <= QUASI_STATIC_ACCELERATION:
            return Transition(dt, rows, coms)
        samples *= 2
    return MotionFailure(f"a standing transition accelerates the CoM by {acceleration:.3f} m/s^2 "
                         f"(at most {QUASI_STATIC_ACCELERATION} m/s^2; CoM height {height:.2f} m)", 0.0, 0)


def standing_configuration(robot: PinocchioRobot, joints: np.ndarray, feet: Feet) -> np.ndarray:
    """The configuration (length nq) of joint vector ``joints`` (rad, ``robot.joint_names``
    order) standing with its right sole flat on ``feet.right`` (as the plan validator
    places a posture): :func:`placed_on` the right foot."""
    return placed_on(robot, joints, "right", feet.right)


def placed_on(robot: PinocchioRobot, joints: np.ndarray, side: str, sole: Pose2D) -> np.ndarray:
    """The configuration (length nq) of joint vector ``joints`` whose ``side`` sole stands
    flat on floor pose ``sole`` (m, m, rad): the free flyer follows from that leg's forward
    kinematics."""
    q = np.concatenate([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], np.asarray(joints, dtype=float)])
    sole_in_base = robot.foot_sole_poses(q)[side]
    base = level_pose((sole.x, sole.y, 0.0), sole.yaw) * sole_in_base.inverse()
    q[:3] = base.translation
    q[3:7] = _quaternion_xyzw(base.rotation)
    return q


def _quaternion_xyzw(rotation: np.ndarray) -> np.ndarray:
    return pin.Quaternion(np.asarray(rotation)).coeffs().copy()  # x, y, z, w


def _smooth(u: float) -> float:
    """A smooth step from 0 to 1 (zero slope at both ends) over ``u`` in [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


def lean_of(configuration: np.ndarray) -> np.ndarray:
    """The waist's lean (3x3) in a configuration (pinocchio's): its orientation less its yaw."""
    return _tilt(np.asarray(configuration, dtype=float)[3:7])


def _tilt(quaternion: np.ndarray) -> np.ndarray:
    """The rotation of a base orientation (quaternion x, y, z, w) less its yaw about z."""
    rotation = pin.Quaternion(np.asarray(quaternion, dtype=float)).normalized().toRotationMatrix()
    yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    return _yaw_matrix(-yaw) @ rotation


def fcl_self_collision(world) -> SelfCollides:
    """The self-collision test of an :class:`~envmanip_tamp.backends.fcl_collision.FclCollisionWorld`
    built with the robot (`FclCollisionWorld.robot_self_collisions`), as :func:`walking_motion`
    takes it: what the planner and the plan validator use."""

    def self_collides(q: np.ndarray) -> bool:
        return bool(world.robot_self_collisions(q))

    return self_collides


def bullet_self_collision(world, joint_names=None) -> SelfCollides:
    """The self-collision test of a :class:`~envmanip_tamp.backends.pybullet_world.PyBulletWorld`
    (its robot posed at each configuration), as :func:`walking_motion` takes it (a second
    engine's opinion, for cross-checks; the planner uses `fcl_self_collision`); ``joint_names``:
    the order of the configurations' joints (pinocchio's, ``PinocchioRobot.joint_names``;
    default the world's own)."""

    def self_collides(q: np.ndarray) -> bool:
        world.set_robot_base_transform(q[:3], q[3:7])
        world.set_robot_joints(q[7:], joint_names)
        return bool(world.self_collisions())

    return self_collides


def _problem(robot: PinocchioRobot, targets: SoleTargets, com: np.ndarray,
             holding: Mapping[str, float] | None,
             settings: WalkingIkSettings) -> tuple[IkProblem, np.ndarray]:
    """The IK problem of the first sample (the others retarget it) and its seed."""
    start = {side: targets.poses[side][0] for side in SIDES}
    yaw = _mean_yaw(start["left"][3], start["right"][3])
    x = (start["left"][0] + start["right"][0]) / 2.0
    y = (start["left"][1] + start["right"][1]) / 2.0
    nominal = robot.nominal_configuration((0.0, 0.0, 0.0))
    forward = float(np.mean([p.translation[0] for p in robot.foot_sole_poses(nominal).values()]))
    base = (x - forward * math.cos(yaw), y - forward * math.sin(yaw), yaw)
    soles = {robot.sole_frame(side): level_pose(p[:3], p[3]) for side, p in start.items()}
    variables = np.concatenate([np.arange(6), supporting_joints(robot, list(soles))])
    if holding:
        held = {robot.joint_names[v - 6] for v in variables[6:]} & set(holding)
        if held:
            raise ValueError(f"the legs walk and cannot be held: {', '.join(sorted(held))}")
    seed = robot.configuration(base, dict(holding or {}))
    n = len(variables)
    structure = (np.triu(np.ones((n, n), dtype=bool)),
                 problem_structure(robot, variables, [], list(soles))[1])
    problem = IkProblem((), MappingProxyType(soles), _UNBOUNDED_FLOOR, seed,
                        variables, variables[6:], structure,
                        com=ComTask(tuple(com[:3 if settings.track_height else 2]),
                                    settings.com_weight, settings.com_tolerance),
                        base_orientation=BaseOrientationTask(_yaw_matrix(yaw),
                                                             settings.upright_weight))
    return problem, seed


def _check(robot: PinocchioRobot, k: int, t: float, configurations: np.ndarray,
           lower: np.ndarray, upper: np.ndarray, sole_offsets: Mapping[str, np.ndarray],
           com_offset: np.ndarray | None, self_collides: SelfCollides | None) -> MotionFailure | None:
    """Why sample ``k`` is not acceptable, or None (see the module docstring)."""
    q = configurations[k]
    joints = q[7:]
    outside = np.flatnonzero((joints < lower - 1e-9) | (joints > upper + 1e-9))
    if len(outside):
        name = robot.joint_names[int(outside[0])]
        return MotionFailure(f"{name} beyond its limits", t, k)
    if k > 0:
        jump = np.abs(joints - configurations[k - 1, 7:])
        worst = int(np.argmax(jump))
        if jump[worst] > MAX_JOINT_STEP:
            return MotionFailure(f"{robot.joint_names[worst]} moves {jump[worst]:.3f} rad in one "
                                 f"sample (at most {MAX_JOINT_STEP} rad)", t, k)
    for side, offset in sole_offsets.items():
        drift = float(np.linalg.norm(offset[:3]))
        if drift > SOLE_TOLERANCE:
            return MotionFailure(f"the {side} sole is {drift * 1000:.1f} mm off its target "
                                 f"(at most {SOLE_TOLERANCE * 1000:.0f} mm)", t, k)
    distance = 0.0 if com_offset is None else float(np.linalg.norm(com_offset))
    if distance > COM_TOLERANCE:
        return MotionFailure(f"the CoM is {distance * 100:.1f} cm off the pattern "
                             f"(at most {COM_TOLERANCE * 100:.0f} cm)", t, k)
    if self_collides is not None and self_collides(q):
        return MotionFailure("the robot collides (with itself or, if tested, the scene)", t, k)
    return None


def _extrapolate(previous: np.ndarray, current: np.ndarray) -> np.ndarray:
    """The next configuration at constant velocity: positions and joints linearly, the
    quaternion linearly and renormalised (small rotations per sample)."""
    seed = 2.0 * current - previous
    quaternion = 2.0 * current[3:7] - previous[3:7]
    seed[3:7] = quaternion / np.linalg.norm(quaternion)
    return seed


def _mean_yaw(a: float, b: float) -> float:
    """The mean heading (rad) of two yaws, continuous with ``a``."""
    return a + wrap(b - a) / 2.0


def _yaw_matrix(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
