"""Whole-body inverse kinematics: each step a small QP, solved by clarabel.

The robot stands with both soles fixed on the floor; one or both hands go to grasp points.
Every iteration linearises the tasks and constraints at the current configuration ``q`` and
solves for a tangent step ``dq`` (length ``nv``: the free-flyer's 6 then the joints), which
is integrated with ``pinocchio.integrate``. The QP's variables are the free-flyer and the
joints that move a tasked hand or a sole (:attr:`IkProblem.variables`); the others (head,
grippers, an untasked arm) keep their seed values::

    minimise   sum_hands  w_pos |J_p dq + e_p|^2  +  w_rot |J_r dq - r|^2
             + w_post |dq_j - (q_nom - q)_j|^2  +  damping |dq|^2
    such that  J_sole dq = -e_sole                         both soles, 6 rows each  (zero cone)
               -n_i . J_com,xy dq <= n_i . c - d_i - m     polygon edges            (nonneg)
               max(lo - q, -step) <= dq <= min(hi - q, step)   limits + trust region (nonneg)

- hand position (3 rows): ``e_p`` = tool frame origin minus target (m), clipped in length;
  ``J_p`` its world-aligned Jacobian.
- hand approach (2 rows): the tool frame's approach axis ``a`` (world) should be the target
  direction ``t``. The cross-product error ``a x t`` (norm sin of the angle) lies in the plane
  orthogonal to ``a``; in an orthonormal basis ``B`` of that plane the rows are
  ``J_r = B^T J_w`` (``J_w`` the world angular Jacobian) and ``r = theta B^T (a x t)/|a x t|``,
  the minimal rotation that turns ``a`` onto ``t``. Rotation about ``a`` is left free.
- soles (6 rows each): position error (m) and rotation error ``log3(R R*^T)`` (rad) of the
  sole frame against its stance pose.
- balance: the floor projection ``c`` of the centre of mass stays inside the support polygon
  (fixed, as the soles are) shrunk by the margin ``m``: edge ``i`` has inward unit normal
  ``n_i`` and offset ``d_i`` (inside: ``n_i . p >= d_i``).
- limits and trust region: a box on ``q + dq`` (exact for revolute joints) intersected with a
  step bound.

The QP is built as an inspectable :class:`~envmanip_tamp.backends.ik_qp.IkQP` by
:func:`build_ik_qp` and solved by :func:`~envmanip_tamp.backends.ik_qp.solve_qp` in one place
(:mod:`envmanip_tamp.backends.ik_qp`); the task linearisations are in
:mod:`envmanip_tamp.backends.ik_tasks`. :func:`solve_ik` runs a trust-region loop over such steps and
reports which constraints held the result back; :func:`diagnose` tells "unreachable" from
"unbalanced" and "joint limit" by re-solving with one constraint family relaxed.

Units: m, rad; weights are per m^2 (position) or per rad^2 (angles).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from envmanip_tamp.backends.ik_qp import (
    Cone,
    IkQP,
    QpLayout,
    QpSolution,
    QpWorkspace,
    SparsityPattern,
    dense_to_csc,
    solve_qp,
)
from envmanip_tamp.backends.ik_tasks import (
    Kinematics,
    approach_axis,
    approach_axis_jacobian,
    approach_rows,
    kinematics,
    polygon_halfplanes,
    sole_error,
)
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot, polygon_margin

__all__ = [
    "Cone", "HandTask", "IkProblem", "IkQP", "IkResult", "IkSettings", "Kinematics", "QpSolution",
    "QpWorkspace",
    "approach_axis", "approach_axis_jacobian", "approach_rows", "build_ik_qp", "diagnose",
    "kinematics", "polygon_halfplanes", "problem_structure", "sole_error", "solve_ik", "solve_qp",
    "standing_problem", "supporting_joints",
]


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
    """

    hands: tuple[HandTask, ...]
    soles: Mapping[str, pin.SE3]
    polygon: np.ndarray
    nominal: np.ndarray
    variables: np.ndarray | None = None
    legs: np.ndarray | None = None
    structure: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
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
                   nominal: np.ndarray | None = None) -> IkProblem:
        """This problem with other hand targets and/or another posture to pull towards, its
        derived fields and sparsity layouts shared (no recomputation: for the many solves of
        one motion). ``hands`` must task the same frames, in the same order."""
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


# --- the QP ----------------------------------------------------------------------------------

def build_ik_qp(robot: PinocchioRobot, problem: IkProblem, kin: Kinematics,
                settings: IkSettings = IkSettings(), radius: float = 1.0) -> IkQP:
    """The QP of one IK step at ``kin.q`` (see the module docstring).

    The QP's variables are the velocity entries ``problem.variables`` of ``dq``; the others
    stay 0. radius: scale (0, 1] of the trust region and of the per-step task clipping.
    """
    variables = problem.variables
    n = len(variables)
    q = kin.q
    hessian = np.zeros((n, n))
    gradient = np.zeros(n)
    task_step = settings.task_step * radius
    for task in problem.hands:
        placement = kin.placements[task.frame]
        jacobian = kin.jacobians[task.frame][:, variables]
        error = placement.translation - np.asarray(task.position)
        length = math.sqrt(float(error @ error))
        if length > task_step:
            error *= task_step / length
        jp = jacobian[:3]
        hessian += settings.w_position * (jp.T @ jp)
        gradient += settings.w_position * (jp.T @ error)
        if task.approach is not None:
            rows, r, _ = approach_rows(placement, jacobian, task.axis, task.approach,
                                       settings.angle_step * radius)
            hessian += settings.w_rotation * (rows.T @ rows)
            gradient -= settings.w_rotation * (rows.T @ r)
    # Posture: joints towards the nominal posture; damping on every variable.
    joints = problem.joint_variables
    diagonal = np.full(n, settings.damping)
    diagonal[joints] += settings.w_posture
    hessian[np.arange(n), np.arange(n)] += diagonal
    configuration_index = variables[joints] + 1     # joint velocity k <-> q[k + 1]
    gradient[joints] -= settings.w_posture * (problem.nominal[configuration_index]
                                              - q[configuration_index])

    blocks, rhs, cones, rows = [], [], [], {}
    start = 0
    if problem.soles:
        blocks.append(np.vstack([kin.jacobians[frame][:, variables] for frame in problem.soles]))
        rhs.append(-np.concatenate([
            kin.sole_errors[frame] if frame in kin.sole_errors
            else sole_error(kin.placements[frame], target)
            for frame, target in problem.soles.items()]))
        cones.append(Cone("zero", blocks[-1].shape[0]))
        rows["soles"] = slice(start, start + blocks[-1].shape[0])
        start += blocks[-1].shape[0]
    nonneg = 0
    if settings.enforce_balance:
        normals, offsets = problem.normals, problem.offsets
        blocks.append(-normals @ kin.com_jacobian[:2][:, variables])
        # A CoM already too close to an edge is asked to recover at most balance_step (m).
        slack = normals @ kin.com[:2] - offsets - settings.margin - settings.margin_boost
        rhs.append(np.maximum(slack, -settings.balance_step * radius))
        rows["balance"] = slice(start, start + len(offsets))
        start += len(offsets)
        nonneg += len(offsets)
    lower, upper, lower_limited, upper_limited = _box(robot, problem, q, settings, radius)
    eye = np.eye(n)
    blocks += [eye, -eye]
    rhs += [upper, -lower]
    rows["box"] = slice(start, start + 2 * n)
    nonneg += 2 * n
    cones.append(Cone("nonneg", nonneg))
    layout = problem.layout(settings.enforce_balance)
    dense = np.vstack(blocks)
    return IkQP(
        P=dense_to_csc(np.triu(hessian)) if layout is None else layout.P.matrix(hessian),
        q=gradient,
        A=dense_to_csc(dense) if layout is None else layout.A.matrix(dense),
        b=np.concatenate(rhs),
        cones=tuple(cones),
        variables=variables,
        rows=MappingProxyType(rows),
        lower=lower,
        upper=upper,
        lower_limited=lower_limited,
        upper_limited=upper_limited,
    )


def _box(robot: PinocchioRobot, problem: IkProblem, q: np.ndarray, settings: IkSettings,
         radius: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bounds on the QP's variables: the trust region, within the joint limits."""
    variables = problem.variables
    step = np.where(problem.leg_mask, settings.leg_step, settings.step)
    step[(variables >= 3) & (variables < 6)] = settings.base_turn_step
    step[variables < 3] = settings.base_step
    step *= radius
    lower, upper = -step, step.copy()
    n = len(variables)
    lower_limited = np.zeros(n, dtype=bool)
    upper_limited = np.zeros(n, dtype=bool)
    if settings.enforce_limits:
        joints = problem.joint_variables
        lo, hi = robot.joint_limits()
        k = variables[joints] - 6                         # index into joint_names
        to_lower = np.minimum(lo[k] - q[k + 7], 0.0)      # <= 0 even if q is outside
        to_upper = np.maximum(hi[k] - q[k + 7], 0.0)
        lower_limited[joints] = to_lower > lower[joints]
        upper_limited[joints] = to_upper < upper[joints]
        lower[joints] = np.maximum(lower[joints], to_lower)
        upper[joints] = np.minimum(upper[joints], to_upper)
    return lower, upper, lower_limited, upper_limited


# --- the loop --------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class IkResult:
    """The outcome of :func:`solve_ik`.

    q: the last configuration (nq,). success: every task within tolerance, soles held,
    balance and limits kept. iterations: QP steps taken. status: ``converged``,
    ``max_iterations``, ``stalled`` or ``infeasible`` (a QP had no solution).
    position_errors (m) and angle_errors (rad, 0 for position-only tasks): per hand task.
    com_margin: CoM distance inside the support polygon (m, negative outside).
    sole_error: largest sole position error (m). limit_active: a joint limit bound the last
    accepted step. balance_active: a balance row bound it, or a QP had no solution.
    """

    q: np.ndarray
    success: bool
    iterations: int
    status: str
    position_errors: tuple[float, ...]
    angle_errors: tuple[float, ...]
    com_margin: float
    sole_error: float
    limit_active: bool = False
    balance_active: bool = False


def solve_ik(robot: PinocchioRobot, problem: IkProblem, seed: np.ndarray,
             settings: IkSettings = IkSettings(), workspace: QpWorkspace | None = None) -> IkResult:
    """Iterate QP steps from configuration ``seed`` (nq,) until the tasks are met, the
    iteration budget runs out or the error stops decreasing.

    ``workspace`` keeps clarabel's solver between calls on problems of one sparsity pattern
    (many solves of one motion); by default each call has its own.

    A trust-region loop: a step is kept only if it lowers the merit (hand errors plus
    penalties on sole drift and lost balance margin); otherwise the step bounds shrink
    (``settings.shrink``) and the QP is solved again. Accepted steps let them grow back.
    """
    frames = [task.frame for task in problem.hands] + list(problem.soles)
    q = _clip_to_limits(robot, seed) if settings.enforce_limits else np.array(seed, dtype=float)
    kin = kinematics(robot, q, frames, problem.soles)
    report = _measure(robot, problem, kin, settings)
    best, stalled, iterations, status, radius = report.merit, 0, 0, "max_iterations", 1.0
    balance_active = False
    last: tuple[IkQP, QpSolution] | None = None   # the last accepted step
    workspace = QpWorkspace() if workspace is None else workspace
    while True:
        if report.satisfied:
            status = "converged"
            break
        if iterations >= settings.max_iterations:
            break
        qp = build_ik_qp(robot, problem, kin, settings, radius)
        solution = solve_qp(qp, workspace)
        iterations += 1
        if solution.x is not None:
            candidate = pin.integrate(robot.model, q, qp.step(solution.x, robot.nv))
            new_kin = kinematics(robot, candidate, frames, problem.soles)
            new_report = _measure(robot, problem, new_kin, settings)
            if new_report.satisfied or new_report.merit < report.merit:
                last = (qp, solution)
                q, kin, report = candidate, new_kin, new_report
                radius = min(1.0, radius * settings.grow)
                if report.merit < best * settings.stall_ratio:
                    best, stalled = report.merit, 0
                else:
                    stalled += 1
                    if stalled >= settings.stall_iterations:
                        status = "stalled"
                        break
                continue
        elif settings.enforce_balance:
            balance_active = True
        radius *= settings.shrink
        if radius < settings.min_radius:
            status = "stalled" if solution.x is not None else "infeasible"
            break
    limit_active = False
    if last is not None:
        limit_active, binding = _active(*last)
        balance_active = balance_active or binding
    return IkResult(
        q=q,
        success=report.satisfied,
        iterations=iterations,
        status=status,
        position_errors=report.position_errors,
        angle_errors=report.angle_errors,
        com_margin=report.com_margin,
        sole_error=report.sole_error,
        limit_active=limit_active,
        balance_active=balance_active,
    )


@dataclass(frozen=True, slots=True)
class _Report:
    position_errors: tuple[float, ...]
    angle_errors: tuple[float, ...]
    com_margin: float
    sole_error: float
    sole_tilt: float
    satisfied: bool
    merit: float


def _measure(robot: PinocchioRobot, problem: IkProblem, kin: Kinematics,
             settings: IkSettings) -> _Report:
    positions, angles = [], []
    for task in problem.hands:
        placement = kin.placements[task.frame]
        error = placement.translation - np.asarray(task.position)
        positions.append(math.sqrt(float(error @ error)))
        if task.approach is None:
            angles.append(0.0)
        else:
            a = approach_axis(placement, task.axis)
            angles.append(float(math.acos(max(-1.0, min(1.0, a @ np.asarray(task.approach))))))
    sole_position = sole_tilt = 0.0
    for frame, target in problem.soles.items():
        error = kin.sole_errors.get(frame)
        if error is None:
            error = sole_error(kin.placements[frame], target)
        sole_position = max(sole_position, math.sqrt(float(error[:3] @ error[:3])))
        sole_tilt = max(sole_tilt, math.sqrt(float(error[3:] @ error[3:])))
    inside = problem.normals @ kin.com[:2] - problem.offsets
    margin = float(inside.min()) if inside.min() >= 0.0 else polygon_margin(problem.polygon,
                                                                              kin.com[:2])
    satisfied = (
        all(p < settings.position_tolerance for p in positions)
        and all(a < settings.angle_tolerance for a in angles)
        and sole_position < settings.sole_tolerance
        and sole_tilt < settings.sole_tolerance
        and (margin >= settings.margin or not settings.enforce_balance)
    )
    merit = (sum(positions)
             + settings.angle_merit * sum(max(0.0, a - 0.5 * settings.angle_tolerance)
                                          for a in angles)
             + settings.sole_merit * (sole_position + 0.1 * sole_tilt))
    if settings.enforce_balance:
        merit += settings.sole_merit * max(0.0, settings.margin - margin)
    return _Report(tuple(positions), tuple(angles), margin, sole_position, sole_tilt, satisfied,
                   merit)


def _active(qp: IkQP, solution: QpSolution, tolerance: float = 1e-6) -> tuple[bool, bool]:
    """Whether a joint-limit side of the box, or a balance row, binds at the QP optimum."""
    dq = solution.x
    at_lower = (dq - qp.lower < tolerance) & qp.lower_limited
    at_upper = (qp.upper - dq < tolerance) & qp.upper_limited
    # A limit reached exactly: its box side is 0 wide (the joint sits at the limit).
    limit = bool(np.any(at_lower | at_upper))
    balance = False
    if "balance" in qp.rows and solution.s is not None:
        balance = bool(np.any(solution.s[qp.rows["balance"]] < tolerance))
    return limit, balance


def _clip_to_limits(robot: PinocchioRobot, q: np.ndarray) -> np.ndarray:
    """``q`` with every joint clipped into its limits."""
    lo, hi = robot.joint_limits()
    q = np.array(q, dtype=float)
    q[7:] = np.clip(q[7:], lo, hi)
    return q


# --- why did it fail? ------------------------------------------------------------------------

def diagnose(robot: PinocchioRobot, problem: IkProblem, seed: np.ndarray,
             settings: IkSettings = IkSettings(), best: IkResult | None = None) -> str:
    """Why the tasks cannot be met from ``seed``: ``joint limit``, ``unbalanced`` or
    ``unreachable``.

    Re-solves with the joint limits relaxed (balance kept): success means a limit is what
    stands in the way. Then with balance relaxed (limits kept): success means the robot would
    have to lean too far. If neither alone helps, the constraint found binding in ``best``
    (the caller's closest failed attempt) is named, balance first; otherwise the target is
    out of reach of the arm and body.
    """
    if solve_ik(robot, problem, seed, replace(settings, enforce_limits=False)).success:
        return "joint limit"
    if solve_ik(robot, problem, seed, replace(settings, enforce_balance=False)).success:
        return "unbalanced"
    if best is not None and best.balance_active:
        return "unbalanced"
    if best is not None and best.limit_active:
        return "joint limit"
    return "unreachable"
