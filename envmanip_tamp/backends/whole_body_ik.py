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
- walking (optional, :attr:`IkProblem.com` and :attr:`IkProblem.base_orientation`): the CoM
  on a target, ``w_com |J_com dq + e_com|^2`` (``e_com`` clipped as a hand error), and the
  base's orientation pulled towards a target (:mod:`~envmanip_tamp.backends.ik_tasks`); the
  soles' targets are then the walking feet's poses. Absent, the QP is as above.

The problem statement (`HandTask`, `IkSettings`, `IkProblem`, `standing_problem`) is
:mod:`envmanip_tamp.backends.ik_problem`. The QP is built as an inspectable :class:`~envmanip_tamp.backends.ik_qp.IkQP` by
:func:`build_ik_qp` and solved by :func:`~envmanip_tamp.backends.ik_qp.solve_qp` in one place
(:mod:`envmanip_tamp.backends.ik_qp`); the task linearisations are in
:mod:`envmanip_tamp.backends.ik_tasks`. :func:`solve_ik` runs a trust-region loop over such steps and
reports which constraints held the result back; :func:`diagnose` tells "unreachable" from
"unbalanced" and "joint limit" by re-solving with one constraint family relaxed.

Units: m, rad; weights are per m^2 (position) or per rad^2 (angles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from envmanip_tamp.backends.ik_problem import (
    HandTask,
    IkProblem,
    IkSettings,
    problem_structure,
    standing_problem,
    supporting_joints,
)
from envmanip_tamp.backends.ik_qp import (
    Cone,
    IkQP,
    QpSolution,
    QpWorkspace,
    solve_qp,
)
from envmanip_tamp.backends.ik_tasks import (
    BaseOrientationTask,
    ComTask,
    Kinematics,
    approach_axis,
    approach_axis_jacobian,
    approach_rows,
    base_orientation_rows,
    com_rows,
    kinematics,
    polygon_halfplanes,
    sole_error,
)
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot, polygon_margin

__all__ = [
    "BaseOrientationTask", "ComTask", "Cone", "HandTask", "IkProblem", "IkQP", "IkResult", "IkSettings", "Kinematics", "QpSolution",
    "QpWorkspace",
    "approach_axis", "approach_axis_jacobian", "approach_rows", "build_ik_qp", "diagnose",
    "kinematics", "polygon_halfplanes", "problem_structure", "sole_error", "solve_ik", "solve_qp",
    "standing_problem", "supporting_joints",
]


# --- the QP ----------------------------------------------------------------------------------

def build_ik_qp(robot: PinocchioRobot, problem: IkProblem, kin: Kinematics,
                settings: IkSettings = IkSettings(), radius: float = 1.0, *, sparse: bool = True) -> IkQP:
    """The QP of one IK step at ``kin.q`` (see the module docstring).

    The QP's variables are the velocity entries ``problem.variables`` of ``dq``; the others
    stay 0. radius: scale (0, 1] of the trust region and of the per-step task clipping.
    sparse: make the CSC ``P`` and ``A`` now (else :func:`solve_qp` makes them if it calls
    clarabel, `IkQP.sparse`).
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
    for rows, error, weight in _walking_terms(problem, kin, task_step):
        hessian += weight * (rows.T @ rows)
        gradient += weight * (rows.T @ error)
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
    qp = IkQP(
        P=None,
        q=gradient,
        A=None,
        b=np.concatenate(rhs),
        cones=tuple(cones),
        variables=variables,
        rows=MappingProxyType(rows),
        lower=lower,
        upper=upper,
        lower_limited=lower_limited,
        upper_limited=upper_limited,
        hessian=hessian,
        constraints=dense,
        layout=layout,
    )
    return qp.sparse() if sparse else qp


def _walking_terms(problem: IkProblem, kin: Kinematics, task_step: float):
    """The cost rows (J, e, weight) of the CoM and base-orientation tasks, if any."""
    if problem.com is not None:
        rows, error, _ = com_rows(kin, problem.com, problem.variables, task_step)
        yield rows, error, problem.com.weight
    if problem.base_orientation is not None:
        rows, error = base_orientation_rows(kin.q, problem.base_orientation, problem.variables)
        yield rows, error, problem.base_orientation.weight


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
    com_error: float = 0.0
    """Distance (m) of the CoM from the problem's CoM task (0 without one)."""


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
        qp = build_ik_qp(robot, problem, kin, settings, radius, sparse=False)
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
        com_error=report.com_error,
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
    com_error: float = 0.0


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
    if problem.com is None:
        return _Report(tuple(positions), tuple(angles), margin, sole_position, sole_tilt,
                       satisfied, merit)
    com_error = com_rows(kin, problem.com, problem.variables)[2]
    return _Report(tuple(positions), tuple(angles), margin, sole_position, sole_tilt,
                   satisfied and com_error < problem.com.tolerance, merit + com_error, com_error)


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
