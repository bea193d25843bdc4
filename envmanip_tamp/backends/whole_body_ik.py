"""Whole-body inverse kinematics: each step a small QP, solved by clarabel.

The robot stands with both soles fixed on the floor; one or both hands go to grasp points.
Every iteration linearises the tasks and constraints at the current configuration ``q`` and
solves for a tangent step ``dq`` (length ``nv``: the free-flyer's 6 then the joints), which
is integrated with ``pinocchio.integrate``::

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

The QP is built as an inspectable :class:`IkQP` by :func:`build_ik_qp` and solved by
:func:`solve_qp` in one place. :func:`solve_ik` runs the loop and reports which constraints
held the result back, so that callers can tell "unreachable" from "unbalanced" and "joint
limit" (:func:`diagnose` re-solves with one constraint family relaxed).

Units: m, rad; weights are per m^2 (position) or per rad^2 (angles).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import clarabel
import numpy as np
import pinocchio as pin
import scipy.sparse as sp

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot, polygon_margin

_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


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
    max_iterations: QP steps per solve. step: trust region on every joint and base rotation
    (rad). base_step: on the base translation (m). task_step: longest hand error corrected
    per step (m); angle_step: largest rotation asked per step (rad); balance_step: largest
    CoM recovery asked per step (m). All four scale with the trust radius, which a rejected
    step multiplies by ``shrink`` and an accepted one by ``grow`` (at most 1); below
    ``min_radius`` the solve stops. stall_iterations: stop after this many accepted steps
    without the merit improving by ``stall_ratio``. sole_merit: merit per m of sole drift
    or of missing CoM margin; angle_merit: merit (m) per rad of approach error.
    enforce_limits, enforce_balance: drop the joint-limit or the balance constraint (for
    diagnosis).
    """

    position_tolerance: float = 0.005
    angle_tolerance: float = 0.15
    sole_tolerance: float = 5e-4
    margin: float = 0.02
    margin_boost: float = 0.002
    w_position: float = 1.0
    w_rotation: float = 0.02
    w_posture: float = 1e-4
    damping: float = 1e-5
    max_iterations: int = 30
    step: float = 0.4
    base_step: float = 0.1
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


@dataclass(frozen=True, slots=True)
class IkProblem:
    """Targets and fixed contacts of one IK solve.

    hands: the hand tasks. soles: sole frame name -> its fixed world pose (the stance).
    polygon: the support polygon (N, 2), counter-clockwise, world xy, m. nominal: the
    posture the regulariser pulls towards (a configuration, length nq). variables: the
    velocity entries the IK moves (sorted; default all ``nq - 1`` of a free-flyer robot);
    the others keep their value from the seed.
    """

    hands: tuple[HandTask, ...]
    soles: Mapping[str, pin.SE3]
    polygon: np.ndarray
    nominal: np.ndarray
    variables: np.ndarray | None = None
    normals: np.ndarray = field(init=False, repr=False)
    offsets: np.ndarray = field(init=False, repr=False)
    joint_variables: np.ndarray = field(init=False, repr=False)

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
    model = robot.model
    moving: set[int] = set(range(6))
    for frame in [task.frame for task in hands] + list(soles):
        joint = model.frames[robot.frame_id(frame)].parentJoint
        moving.update(model.joints[j].idx_v for j in model.supports[joint] if j > 1)
    moving -= {index[name] for name in frozen}
    return IkProblem(tuple(hands), MappingProxyType(soles), robot.support_polygon(nominal),
                     nominal, np.array(sorted(moving)))


# --- linearisations (each tested against finite differences) ---------------------------------

@dataclass(slots=True)
class Kinematics:
    """Forward kinematics and Jacobians of one configuration (scratch, not frozen)."""

    q: np.ndarray
    placements: dict[str, pin.SE3]
    jacobians: dict[str, np.ndarray]   # frame -> (6, nv), world-aligned, at the frame origin
    com: np.ndarray                    # (3,), m
    com_jacobian: np.ndarray           # (3, nv)


def kinematics(robot: PinocchioRobot, q: np.ndarray, frames: Sequence[str]) -> Kinematics:
    """Placements and world-aligned Jacobians of ``frames`` and the CoM at ``q``."""
    model, data = robot.model, robot.data
    com_jacobian = pin.jacobianCenterOfMass(model, data, q, False).copy()  # also runs FK
    com = data.com[0].copy()
    pin.computeJointJacobians(model, data, q)
    placements, jacobians = {}, {}
    for name in frames:
        fid = robot.frame_id(name)
        placements[name] = pin.updateFramePlacement(model, data, fid).copy()
        jacobians[name] = pin.getFrameJacobian(model, data, fid, _WORLD).copy()
    return Kinematics(q, placements, jacobians, com, com_jacobian)


def approach_axis(placement: pin.SE3, axis: Sequence[float]) -> np.ndarray:
    """The tool's approach axis in world coordinates (unit)."""
    return placement.rotation @ np.asarray(axis, dtype=float)


def approach_axis_jacobian(placement: pin.SE3, jacobian: np.ndarray,
                           axis: Sequence[float]) -> np.ndarray:
    """d(approach axis)/d(dq), (3, nv): ``a' = w x a``, so ``-[a]_x J_w``."""
    a = approach_axis(placement, axis)
    return -_skew(a) @ jacobian[3:]


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.array([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                     u[0] * v[1] - u[1] * v[0]])


def approach_rows(placement: pin.SE3, jacobian: np.ndarray, axis: Sequence[float],
                  target: Sequence[float], max_angle: float = math.pi
                  ) -> tuple[np.ndarray, np.ndarray, float]:
    """The 2 approach rows ``(J_r (2, nv), r (2,), angle)`` (see the module docstring).

    ``J_r dq = r`` asks for the minimal rotation (clipped to ``max_angle``, rad) that turns
    the approach axis onto ``target``; rotation about the axis is free. angle: the current
    angle between them, rad.
    """
    a = approach_axis(placement, axis)
    t = np.asarray(target, dtype=float)
    basis = _orthonormal_complement(a)                       # (3, 2), columns orthogonal to a
    cross = _cross(a, t)
    sine, cosine = math.sqrt(float(cross @ cross)), float(a @ t)
    angle = math.atan2(sine, cosine)
    direction = cross / sine if sine > 1e-9 else basis[:, 0]  # antipodal: any orthogonal turn
    rows = basis.T @ jacobian[3:]
    return rows, min(angle, max_angle) * (basis.T @ direction), angle


def sole_error(placement: pin.SE3, target: pin.SE3) -> np.ndarray:
    """Sole error (6,): position (m) and world rotation vector ``log3(R R*^T)`` (rad)."""
    rotation = pin.log3(placement.rotation @ target.rotation.T)
    return np.concatenate([placement.translation - target.translation, rotation])


def polygon_halfplanes(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inward unit normals (N, 2) and offsets (N,) of a counter-clockwise polygon's edges:
    a point ``p`` is inside iff ``normals @ p >= offsets``."""
    polygon = np.asarray(polygon, dtype=float)
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.einsum("ij,ij->i", normals, polygon)


# --- the QP ----------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Cone:
    """A block of constraint rows: ``kind`` ``zero`` (``A x = b``) or ``nonneg``
    (``A x <= b``), ``dim`` rows."""

    kind: str
    dim: int


@dataclass(frozen=True, slots=True)
class IkQP:
    """One IK step as clarabel's standard form: minimise ``1/2 x'Px + q'x`` subject to
    ``Ax + s = b``, ``s`` in the cones, in order.

    The variables ``x`` are the entries ``variables`` of the tangent step ``dq`` (n of
    them). P: (n, n) upper-triangular CSC (clarabel reads only that triangle). q: (n,).
    A: (m, n) CSC. b: (m,). cones: the row blocks in order. rows: name -> row slice of each
    constraint family (``soles``, ``balance``, ``box``). lower, upper: the box on ``x``
    (also present as rows of ``A``); lower_limited, upper_limited: which box sides come
    from joint limits rather than the trust region (bool (n,) each).
    """

    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    cones: tuple[Cone, ...]
    variables: np.ndarray | None = None
    rows: Mapping[str, slice] = field(default_factory=dict)
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    lower_limited: np.ndarray | None = None
    upper_limited: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of variables."""
        return self.P.shape[0]

    def step(self, x: np.ndarray, nv: int) -> np.ndarray:
        """The full tangent step (nv,) of a solution ``x`` (zeros off the variables)."""
        dq = np.zeros(nv)
        dq[self.variables] = x
        return dq

    def dense_P(self) -> np.ndarray:
        """The full symmetric cost matrix (for inspection)."""
        upper = self.P.toarray()
        return upper + np.triu(upper, 1).T


@dataclass(frozen=True, slots=True)
class QpSolution:
    """x: the QP's solution (one entry per variable), ``None`` if it has none.
    status: clarabel's status name. z: the duals, s: the slacks of the constraint rows."""

    x: np.ndarray | None
    status: str
    z: np.ndarray | None = None
    s: np.ndarray | None = None


_SETTINGS_CACHE: list[clarabel.DefaultSettings] = []


def _clarabel_settings() -> clarabel.DefaultSettings:
    if not _SETTINGS_CACHE:
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.max_iter = 60
        settings.tol_gap_abs = settings.tol_gap_rel = 1e-7
        settings.tol_feas = 1e-7
        settings.iterative_refinement_enable = False
        settings.presolve_enable = False
        settings.chordal_decomposition_enable = False
        settings.max_threads = 1
        _SETTINGS_CACHE.append(settings)
    return _SETTINGS_CACHE[0]


def solve_qp(qp: IkQP) -> QpSolution:
    """Solve ``qp`` with clarabel. Solved (or almost solved) gives ``x``; otherwise
    ``x`` is ``None`` and ``status`` says why (``PrimalInfeasible`` ...)."""
    cones = [clarabel.ZeroConeT(c.dim) if c.kind == "zero" else clarabel.NonnegativeConeT(c.dim)
             for c in qp.cones]
    solver = clarabel.DefaultSolver(qp.P, qp.q, qp.A, qp.b, cones, _clarabel_settings())
    solution = solver.solve()
    status = str(solution.status).split(".")[-1]
    if status in ("Solved", "AlmostSolved"):
        return QpSolution(np.asarray(solution.x), status, np.asarray(solution.z),
                          np.asarray(solution.s))
    return QpSolution(None, status)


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
        rhs.append(-np.concatenate([sole_error(kin.placements[frame], target)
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
    return IkQP(
        P=_csc(np.triu(hessian)),
        q=gradient,
        A=_csc(np.vstack(blocks)),
        b=np.concatenate(rhs),
        cones=tuple(cones),
        variables=variables,
        rows=MappingProxyType(rows),
        lower=lower,
        upper=upper,
        lower_limited=lower_limited,
        upper_limited=upper_limited,
    )


def _csc(matrix: np.ndarray) -> sp.csc_matrix:
    """The CSC form of a dense matrix, exact zeros left out."""
    columns, rows = np.nonzero(matrix.T)
    indptr = np.zeros(matrix.shape[1] + 1, dtype=np.int32)
    np.cumsum(np.bincount(columns, minlength=matrix.shape[1]), out=indptr[1:])
    return sp.csc_matrix((matrix.T[columns, rows], rows.astype(np.int32), indptr),
                         shape=matrix.shape, copy=False)


def _box(robot: PinocchioRobot, problem: IkProblem, q: np.ndarray, settings: IkSettings,
         radius: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bounds on the QP's variables: the trust region, within the joint limits."""
    variables = problem.variables
    step = np.where(variables < 3, settings.base_step, settings.step) * radius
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
    sole_error: largest sole position error (m). limit_active: a joint stood at one of its
    limits in the last step. balance_active: a balance row was binding in the last step.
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
             settings: IkSettings = IkSettings()) -> IkResult:
    """Iterate QP steps from configuration ``seed`` (nq,) until the tasks are met, the
    iteration budget runs out or the error stops decreasing.

    A trust-region loop: a step is kept only if it lowers the merit (hand errors plus
    penalties on sole drift and lost balance margin); otherwise the step bounds shrink
    (``settings.shrink``) and the QP is solved again. Accepted steps let them grow back.
    """
    frames = [task.frame for task in problem.hands] + list(problem.soles)
    q = _clip_to_limits(robot, seed, problem) if settings.enforce_limits else np.array(seed, dtype=float)
    kin = kinematics(robot, q, frames)
    report = _measure(robot, problem, kin, settings)
    best, stalled, iterations, status, radius = report.merit, 0, 0, "max_iterations", 1.0
    limit_active = balance_active = False
    while True:
        if report.satisfied:
            status = "converged"
            break
        if iterations >= settings.max_iterations:
            break
        qp = build_ik_qp(robot, problem, kin, settings, radius)
        solution = solve_qp(qp)
        iterations += 1
        if solution.x is not None:
            candidate = pin.integrate(robot.model, q, qp.step(solution.x, robot.nv))
            new_kin = kinematics(robot, candidate, frames)
            new_report = _measure(robot, problem, new_kin, settings)
            if new_report.satisfied or new_report.merit < report.merit:
                limit_active, balance_active = _active(qp, solution)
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
        positions.append(float(np.linalg.norm(placement.translation - np.asarray(task.position))))
        if task.approach is None:
            angles.append(0.0)
        else:
            a = approach_axis(placement, task.axis)
            angles.append(float(math.acos(max(-1.0, min(1.0, a @ np.asarray(task.approach))))))
    sole_position = sole_tilt = 0.0
    for frame, target in problem.soles.items():
        error = sole_error(kin.placements[frame], target)
        sole_position = max(sole_position, float(np.linalg.norm(error[:3])))
        sole_tilt = max(sole_tilt, float(np.linalg.norm(error[3:])))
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


def _clip_to_limits(robot: PinocchioRobot, q: np.ndarray, problem: IkProblem) -> np.ndarray:
    """``q`` with the IK's joints clipped into their limits (the frozen ones are left)."""
    lo, hi = robot.joint_limits()
    q = np.array(q, dtype=float)
    k = problem.variables[problem.joint_variables] - 6
    q[k + 7] = np.clip(q[k + 7], lo[k], hi[k])
    return q


# --- why did it fail? ------------------------------------------------------------------------

def diagnose(robot: PinocchioRobot, problem: IkProblem, seed: np.ndarray,
             settings: IkSettings = IkSettings()) -> str:
    """Why the tasks cannot be met from ``seed``: ``joint limit``, ``unbalanced`` or
    ``unreachable``.

    Re-solves with the joint limits relaxed (balance kept): success means a limit is what
    stands in the way. Then with balance relaxed (limits kept): success means the robot would
    have to lean too far. Otherwise the target is out of reach of the arm and body.
    """
    relaxed_limits = solve_ik(robot, problem, seed, replace(settings, enforce_limits=False))
    if relaxed_limits.success:
        return "joint limit"
    relaxed_balance = solve_ik(robot, problem, seed, replace(settings, enforce_balance=False))
    if relaxed_balance.success:
        return "unbalanced"
    return "unreachable"


# --- small helpers ---------------------------------------------------------------------------

def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _orthonormal_complement(a: np.ndarray) -> np.ndarray:
    """Two unit columns orthogonal to unit ``a`` and to each other, (3, 2)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = _cross(a, helper)
    u /= math.sqrt(float(u @ u))
    return np.stack([u, _cross(a, u)], axis=1)
