"""The statement of a whole-body IK problem (`envmanip_tamp.backends.whole_body_ik`): the hand
tasks, the loop's settings, the problem (soles, support polygon, variables, sparsity) and
`standing_problem`, which builds one for a robot standing at a floor pose. Units: m, rad."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from envmanip_tamp.backends.ik_qp import QpLayout, SparsityPattern
from envmanip_tamp.backends.ik_tasks import BaseOrientationTask, ComTask, polygon_halfplanes
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot

# --- problem statement -----------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class HandTask:
    """One hand on a grasp point.

    frame: the tool frame (``right_tool`` ...). position: target of its origin, world, m.
    approach: target direction (world unit vector) of the tool's approach axis, or ``None``
    for a position-only task. axis: the approach axis in the tool frame (unit).
    """

    frame: str
    position: tuple[float, float, float]
    approach: tuple[float, float, float] | None = None
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class IkSettings:
    """Weights, tolerances and limits of the IK loop.

    position_tolerance: hand position error accepted (m). angle_tolerance: approach-axis
    angle accepted (rad). sole_tolerance: sole position error accepted (m; rad for its tilt).
    margin: CoM distance inside the support polygon required (m). margin_boost: extra margin
    asked of the linearised constraint so the nonlinear result keeps ``margin`` (m).
    w_position (per m^2), w_rotation (per rad^2), w_posture (per rad^2), damping: the cost
    weights. max_iterations: QP steps per solve.

    Trust region: step bounds every joint's step (rad); leg_step the joints that move only a
    sole (rad), base_turn_step the base rotation (rad), base_step its translation (m): the
    legs and base carry the soles' equality constraints through a long lever, so their
    steps stay small. task_step: longest hand error corrected per step (m); angle_step:
    largest rotation asked per step (rad); balance_step: largest CoM recovery asked per
    step (m). All of them scale with the trust radius, which a rejected step multiplies by
    ``shrink`` and an accepted one by ``grow`` (at most 1); below ``min_radius`` the solve
    stops. stall_iterations: stop after this many accepted steps
    without the merit improving by ``stall_ratio``. sole_merit: merit per m of sole drift
    or of missing CoM margin; angle_merit: merit (m) per rad of approach error.
    enforce_limits, enforce_balance: drop the joint-limit or the balance constraint (for
    diagnosis).
    """

    position_tolerance: float = 0.005
    angle_tolerance: float = 0.15
    sole_tolerance: float = 8e-4
    margin: float = 0.02
    margin_boost: float = 0.002
    w_position: float = 1.0
    w_rotation: float = 0.02
    w_posture: float = 1e-4
    damping: float = 1e-5
    max_iterations: int = 30
    step: float = 0.4
    leg_step: float = 0.2
    base_step: float = 0.1
    base_turn_step: float = 0.15
    task_step: float = 0.25
    angle_step: float = 0.6
    balance_step: float = 0.01
    shrink: float = 0.3
    grow: float = 2.0
    min_radius: float = 0.01
    stall_iterations: int = 4
    stall_ratio: float = 0.95
    sole_merit: float = 10.0
    angle_merit: float = 0.1
    enforce_limits: bool = True
    enforce_balance: bool = True


@dataclass(frozen=True, slots=True, eq=False)
class IkProblem:
    """Targets and fixed contacts of one IK solve.

    hands: the hand tasks. soles: sole frame name -> its fixed world pose (the stance).
    polygon: the support polygon (N, 2), counter-clockwise, world xy, m. nominal: the
    posture the regulariser pulls towards (a configuration, length nq). variables: the
    velocity entries the IK moves (sorted; default all ``nq - 1`` of a free-flyer robot);
    the others keep their value from the seed. legs: the velocity entries of joints that move
    a sole but no hand (their steps are bounded by ``IkSettings.leg_step``). structure: the
    entries of the cost matrix (n, n) and of the sole rows (6 per sole, n) that the robot's
    kinematic tree lets be non-zero, as boolean masks over the variables; with it every QP
    of the problem has the same sparsity pattern, so that one clarabel solver is updated
    rather than rebuilt (:class:`QpWorkspace`). :func:`standing_problem` fills it in.
    com: an optional CoM task (a cost; its ``structure`` must then couple all variables);
    base_orientation: an optional pull of the base's orientation (a cost). Both are for
    walking motions; without them a problem is as before.
    """

    hands: tuple[HandTask, ...]
    soles: Mapping[str, pin.SE3]
    polygon: np.ndarray
    nominal: np.ndarray
    variables: np.ndarray | None = None
    legs: np.ndarray | None = None
    structure: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    com: ComTask | None = None
    base_orientation: BaseOrientationTask | None = None
    normals: np.ndarray = field(init=False, repr=False)
    offsets: np.ndarray = field(init=False, repr=False)
    joint_variables: np.ndarray = field(init=False, repr=False)
    leg_mask: np.ndarray = field(init=False, repr=False)
    _layouts: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        normals, offsets = polygon_halfplanes(self.polygon)
        object.__setattr__(self, "normals", normals)
        object.__setattr__(self, "offsets", offsets)
        if self.variables is None:
            variables = np.arange(len(self.nominal) - 1)
        else:
            variables = np.unique(np.asarray(self.variables, dtype=int))
            if not np.array_equal(variables[:6], np.arange(6)):
                raise ValueError("the free-flyer's 6 velocity entries must be variables")
        object.__setattr__(self, "variables", variables)
        object.__setattr__(self, "joint_variables", np.flatnonzero(variables >= 6))
        legs = () if self.legs is None else self.legs
        object.__setattr__(self, "leg_mask", np.isin(variables, legs))
        object.__setattr__(self, "_layouts", {})  # sparsity patterns, built on first use

    def retargeted(self, *, hands: Sequence[HandTask] | None = None,
                   nominal: np.ndarray | None = None,
                   soles: Mapping[str, pin.SE3] | None = None, com: ComTask | None = None,
                   base_orientation: BaseOrientationTask | None = None) -> IkProblem:
        """This problem with other hand targets and/or another posture to pull towards, its
        derived fields and sparsity layouts shared (no recomputation: for the many solves of
        one motion). ``hands`` must task the same frames, in the same order; ``soles`` the
        same sole frames (other poses: a walking foot); ``com`` and ``base_orientation``
        replace tasks the problem already has."""
        if soles is not None and tuple(soles) != tuple(self.soles):
            raise ValueError("retargeted() keeps the sole frames; build a new problem instead")
        if (com is not None and self.com is None) or (
                base_orientation is not None and self.base_orientation is None):
            raise ValueError("retargeted() keeps the tasks; build a new problem instead")
        if hands is not None:
            hands = tuple(hands)
            if tuple(h.frame for h in hands) != tuple(h.frame for h in self.hands):
                raise ValueError("retargeted() keeps the tasked frames; build a new problem instead")
        clone = object.__new__(IkProblem)
        for name in IkProblem.__slots__:
            object.__setattr__(clone, name, getattr(self, name))
        if hands is not None:
            object.__setattr__(clone, "hands", hands)
        if nominal is not None:
            object.__setattr__(clone, "nominal", nominal)
        for name, value in (("soles", soles), ("com", com), ("base_orientation", base_orientation)):
            if value is not None:
                object.__setattr__(clone, name, value)
        return clone

    def layout(self, balance: bool) -> QpLayout | None:
        """The CSC index arrays of the QP's P and A under :attr:`structure` (``None``
        without one), with or without the balance rows."""
        if self.structure is None:
            return None
        if balance not in self._layouts:
            n = len(self.variables)
            eye = np.eye(n, dtype=bool)
            blocks = [self.structure[1]] if self.soles else []
            if balance:
                blocks.append(np.ones((len(self.offsets), n), dtype=bool))
            self._layouts[balance] = QpLayout(SparsityPattern.of(self.structure[0]),
                                             SparsityPattern.of(np.vstack(blocks + [eye, eye])))
        return self._layouts[balance]


def standing_problem(robot: PinocchioRobot, base_pose: Sequence[float],
                     hands: Sequence[HandTask], frozen: Sequence[str] = ()) -> IkProblem:
    """The problem of reaching ``hands`` with the soles where the nominal posture at floor
    pose ``base_pose`` = (x, y, yaw) (m, m, rad) puts them.

    Only the joints that move a tasked hand or a sole are variables (for hrp2 with one hand
    tasked: legs, chest and that arm; the head, the grippers and the other arm keep their
    seed values), less the joints named in ``frozen``.
    """
    nominal = robot.nominal_configuration(base_pose)
    soles = {robot.sole_frame(side): pose for side, pose in robot.foot_sole_poses(nominal).items()}
    index = {name: 6 + k for k, name in enumerate(robot.joint_names)}
    unknown = [name for name in frozen if name not in index]
    if unknown:
        raise ValueError(f"unknown joints to freeze: {', '.join(unknown)}")
    arms = set(supporting_joints(robot, [task.frame for task in hands]))
    legs = set(supporting_joints(robot, list(soles)))
    variables = np.array(sorted((set(range(6)) | arms | legs) - {index[name] for name in frozen}))
    return IkProblem(tuple(hands), MappingProxyType(soles), robot.support_polygon(nominal),
                     nominal, variables, np.array(sorted(legs - arms), dtype=int),
                     problem_structure(robot, variables, [task.frame for task in hands], list(soles)))


def problem_structure(robot: PinocchioRobot, variables: np.ndarray, hand_frames: Sequence[str],
                      sole_frames: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """The `IkProblem.structure` of a problem over the velocity entries ``variables`` (sorted)
    with hand tasks on ``hand_frames`` and soles ``sole_frames``: what can be non-zero. A hand
    task couples the joints below that hand; a sole row sees the free flyer and the joints
    below that sole."""
    variables = np.asarray(variables, dtype=int)
    cost = np.eye(len(variables), dtype=bool)
    for frame in hand_frames:
        below = np.isin(variables, supporting_joints(robot, [frame])) | (variables < 6)
        cost |= np.outer(below, below)
    sole_rows = np.vstack([
        np.tile(np.isin(variables, supporting_joints(robot, [frame])) | (variables < 6), (6, 1))
        for frame in sole_frames]) if sole_frames else np.zeros((0, len(variables)), dtype=bool)
    return np.triu(cost), sole_rows


def supporting_joints(robot: PinocchioRobot, frames: Sequence[str]) -> np.ndarray:
    """Velocity indices (sorted, >= 6) of the joints that move any of ``frames``; joint
    velocity ``v`` is configuration entry ``v + 1``."""
    model = robot.model
    joints = (model.frames[robot.frame_id(frame)].parentJoint for frame in frames)
    found = {model.joints[j].idx_v for joint in joints for j in model.supports[joint] if j > 1}
    return np.array(sorted(found), dtype=int)
