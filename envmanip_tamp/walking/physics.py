"""Physics replay of a walking motion: does the pattern keep the robot upright for real?

Issue 11, item 7. :func:`replay` loads the robot's URDF in a PyBullet client of its own
(its real inertias, ``URDF_USE_INERTIA_FROM_FILE``; collision boxes as contacts) on a flat
floor (a plane at z = 0, Coulomb friction :attr:`PhysicsSettings.friction` on floor and
links), spawns it in the motion's first posture with the soles on the floor, and steps the
physics at :attr:`PhysicsSettings.time_step` (1 kHz) while every actuated joint is position
controlled (PyBullet's ``POSITION_CONTROL`` motors, torque bounded by the URDF's ``effort``)
at the motion's targets, interpolated between its samples by a cubic spline (positions and
velocities). The free flyer is not actuated: only the feet on the floor hold the robot up.
After the motion the last posture is held for :attr:`PhysicsSettings.hold` seconds.

It reports (:class:`PhysicsReport`) the root link's height against the motion's planned
one and against the description's ``base_height``, its tilt, and foot sliding: the largest
horizontal displacement of a sole centre while that foot stands (every sample where it is
not the swing foot; measured from where it stood at the start of each stance).

PyBullet is reached through :mod:`envmanip_tamp.backends.bullet_client` (its quiet import and
its own client; never the global one). Units: m, rad, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from envmanip_tamp.backends.bullet_client import connect, pybullet, quiet
from envmanip_tamp.walking.motion import WalkingMotion
from envmanip_tamp.walking.steps import Feet, support_states
from envmanip_tamp.world.robot import SIDES, RobotDescription
from envmanip_tamp.world.walking_params import WalkingParameters

GRAVITY = 9.81
"""m/s^2."""


@dataclass(frozen=True, slots=True)
class PhysicsSettings:
    """The simulation and its joint controller.

    time_step: physics period (s). position_gain, velocity_gain: PyBullet's motor gains (the
    position and velocity error weights of its motor constraint, dimensionless). friction:
    lateral friction coefficient of the floor and of every robot link. solver_iterations:
    PyBullet's constraint solver iterations per step. hold: time (s) the last posture is
    held after the motion. spawn_clearance: the soles start this high above the floor (m),
    so that the first contact is not a penetration.
    """

    time_step: float = 1e-3
    position_gain: float = 0.3
    velocity_gain: float = 1.0
    friction: float = 1.0
    solver_iterations: int = 100
    hold: float = 0.5
    spawn_clearance: float = 1e-3


@dataclass(frozen=True, slots=True)
class PhysicsReport:
    """What the replay measured (every physics step).

    height_error: largest |root height - planned root height| (m). nominal_height_error:
    largest |root height - description.base_height| (m). max_tilt: largest angle of the
    root's z axis from the vertical (rad). slip: largest horizontal displacement of a
    standing sole within one stance (m); slip_side, slip_t: which sole and when (s).
    final_base: the root's (x, y, z) at the end (m). duration: simulated time (s).
    """

    height_error: float
    nominal_height_error: float
    max_tilt: float
    slip: float
    slip_side: str
    slip_t: float
    final_base: tuple[float, float, float]
    duration: float

    def upright(self, height: float = 0.05, slip: float = 0.02) -> bool:
        """Whether the root stayed within ``height`` (m) of the planned and the nominal
        height and no standing sole slid more than ``slip`` (m): issue 11's criterion."""
        return (self.height_error <= height and self.nominal_height_error <= height
                and self.slip <= slip)


def plan_step_motion(robot, joints: np.ndarray, footsteps, start: Feet, params: WalkingParameters,
                     dt: float) -> WalkingMotion:
    """A plan's walking step as a :class:`~envmanip_tamp.walking.motion.WalkingMotion` to
    replay: its joint vectors (``joints`` (T, n), rad, every ``dt`` s) placed as the plan
    validator places them (the support foot's sole flat on its footstep, the right one in
    double support; `envmanip_tamp.walking.steps.support_states`), the soles and CoM as
    achieved. ``footsteps``: the step's, as :class:`~envmanip_tamp.walking.steps.Footstep`;
    ``start``: the feet before them. ``robot``: its
    :class:`~envmanip_tamp.backends.pinocchio_robot.PinocchioRobot`."""
    from envmanip_tamp.walking.motion import SoleTargets, placed_on

    joints = np.asarray(joints, dtype=float)
    times = np.arange(len(joints)) * dt
    states = support_states(footsteps, start, params, times)
    configurations = np.array([placed_on(robot, q, side, pose) for q, (side, pose, _, _) in zip(joints, states,
                                                                                                strict=True)])
    soles = {side: np.empty((len(times), 4)) for side in SIDES}
    com = np.empty((len(times), 3))
    for k, q in enumerate(configurations):
        com[k] = robot.com(q)
        for side, pose in robot.foot_sole_poses(q).items():
            soles[side][k] = (*pose.translation, math.atan2(pose.rotation[1, 0], pose.rotation[0, 0]))
    support = tuple((side if swinging else "both") for side, _, swinging, _ in states)
    targets = SoleTargets(poses=soles, support=support)
    return WalkingMotion(dt=dt, t=times, joint_names=robot.joint_names, q=joints, base=configurations[:, :7],
                         soles=soles, sole_targets=targets, com=com, com_targets=com, com_axes=2,
                         iterations=np.zeros(len(times), dtype=int))


def replay(description: RobotDescription, motion: WalkingMotion,
           settings: PhysicsSettings = PhysicsSettings()) -> PhysicsReport:
    """Replay ``motion`` of the robot ``description`` in PyBullet's physics (see the module
    docstring) and measure how well the robot stays upright."""
    client = connect()
    try:
        return _Replay(client, description, motion, settings).run()
    finally:
        client.disconnect()


class _Replay:
    """One replay's client, robot and bookkeeping (scratch state)."""

    def __init__(self, client, description: RobotDescription, motion: WalkingMotion,
                 settings: PhysicsSettings):
        self.c, self.description, self.motion, self.settings = client, description, motion, settings
        c = client
        c.setGravity(0.0, 0.0, -GRAVITY)
        c.setTimeStep(settings.time_step)
        c.setPhysicsEngineParameter(numSolverIterations=settings.solver_iterations)
        floor = c.createMultiBody(0.0, c.createCollisionShape(pybullet.GEOM_PLANE))
        c.changeDynamics(floor, -1, lateralFriction=settings.friction)
        with quiet():
            self.robot = c.loadURDF(str(description.urdf_path), useFixedBase=False,
                                    flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        info = c.getDynamicsInfo(self.robot, -1)
        self.inertial = (info[3], info[4])
        joints, links = {}, {}
        for i in range(c.getNumJoints(self.robot)):
            joint = c.getJointInfo(self.robot, i)
            joints[joint[1].decode()] = i
            links[joint[12].decode()] = i
            c.changeDynamics(self.robot, i, lateralFriction=settings.friction)
        self.joints = [joints[name] for name in motion.joint_names]
        effort = {j.name: j.effort for j in description.joints}
        self.forces = [effort[name] for name in motion.joint_names]
        self.feet = {side: (links[description.feet[side].link], description.feet[side].sole)
                     for side in SIDES}

    def _set_root(self, position, quaternion) -> None:
        com, orientation = self.c.multiplyTransforms(list(position), list(quaternion),
                                                     *self.inertial)
        self.c.resetBasePositionAndOrientation(self.robot, com, orientation)

    def _root(self) -> tuple[np.ndarray, np.ndarray]:
        c = self.c
        position, orientation = c.getBasePositionAndOrientation(self.robot)
        frame = c.multiplyTransforms(position, orientation, *c.invertTransform(*self.inertial))
        return np.asarray(frame[0]), np.asarray(frame[1])

    def _sole(self, side: str) -> np.ndarray:
        link, offset = self.feet[side]
        state = self.c.getLinkState(self.robot, link, computeForwardKinematics=True)
        return np.asarray(self.c.multiplyTransforms(state[4], state[5], list(offset),
                                                    [0.0, 0.0, 0.0, 1.0])[0])

    def run(self) -> PhysicsReport:
        c, motion, settings = self.c, self.motion, self.settings
        times = motion.t - motion.t[0]
        spline = CubicSpline(times, motion.q, axis=0, bc_type="clamped")
        velocity = spline.derivative()
        base = motion.base[0].copy()
        base[2] += settings.spawn_clearance
        self._set_root(base[:3], base[3:7])
        for index, value in zip(self.joints, motion.q[0]):
            c.resetJointState(self.robot, index, float(value))
        swinging = {side: np.array([s == _other(side) for s in motion.sole_targets.support])
                    for side in SIDES}
        anchor: dict[str, np.ndarray | None] = {side: None for side in SIDES}
        worst = {"height": 0.0, "nominal": 0.0, "tilt": 0.0, "slip": 0.0}
        slip_side, slip_t = SIDES[0], 0.0
        steps = round((times[-1] + settings.hold) / settings.time_step)
        for n in range(1, steps + 1):
            t = n * settings.time_step
            tc = min(t, times[-1])
            c.setJointMotorControlArray(
                self.robot, self.joints, pybullet.POSITION_CONTROL,
                targetPositions=spline(tc).tolist(),
                targetVelocities=(velocity(tc) if t < times[-1] else 0.0 * motion.q[0]).tolist(),
                forces=self.forces,
                positionGains=[settings.position_gain] * len(self.joints),
                velocityGains=[settings.velocity_gain] * len(self.joints))
            c.stepSimulation()
            position, orientation = self._root()
            k = min(round(tc / motion.dt), len(times) - 1)
            planned = float(np.interp(tc, times, motion.base[:, 2]))
            worst["height"] = max(worst["height"], abs(position[2] - planned))
            worst["nominal"] = max(worst["nominal"],
                                   abs(position[2] - self.description.base_height))
            worst["tilt"] = max(worst["tilt"], _tilt(orientation))
            for side in SIDES:
                if swinging[side][k]:
                    anchor[side] = None
                    continue
                sole = self._sole(side)
                if anchor[side] is None:
                    anchor[side] = sole
                slide = float(np.hypot(*(sole[:2] - anchor[side][:2])))
                if slide > worst["slip"]:
                    worst["slip"], slip_side, slip_t = slide, side, t
        position, _ = self._root()
        return PhysicsReport(worst["height"], worst["nominal"], worst["tilt"], worst["slip"],
                             slip_side, slip_t, tuple(float(v) for v in position),
                             steps * settings.time_step)


def _other(side: str) -> str:
    return "left" if side == "right" else "right"


def _tilt(quaternion: np.ndarray) -> float:
    """Angle (rad) of a frame's z axis from the world's vertical."""
    x, y, _, _ = quaternion
    zz = 1.0 - 2.0 * (x * x + y * y)   # the z component of the rotated z axis
    return math.acos(max(-1.0, min(1.0, zz)))
