"""The QP of one whole-body IK step in clarabel's standard form, and its solution.

:class:`IkQP` is what :func:`~envmanip_tamp.backends.whole_body_ik.build_ik_qp` builds: a small
value a test can inspect (P upper-triangular CSC, the cones in order, named row blocks).
:func:`solve_qp` is the one place clarabel is called; a :class:`QpWorkspace` keeps a solver
between QPs of one sparsity pattern and updates its data instead of rebuilding it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import clarabel
import numpy as np
import scipy.sparse as sp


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

    P and A are None in a QP built without them (`build_ik_qp` with ``sparse=False``): its
    dense ``hessian`` and ``constraints`` and its ``layout`` then make them when a solver
    needs them (:meth:`sparse`); the walking IK's steps mostly need no solver at all.
    """

    P: sp.csc_matrix | None
    q: np.ndarray
    A: sp.csc_matrix | None
    b: np.ndarray
    cones: tuple[Cone, ...]
    variables: np.ndarray | None = None
    rows: Mapping[str, slice] = field(default_factory=dict)
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    lower_limited: np.ndarray | None = None
    upper_limited: np.ndarray | None = None
    hessian: np.ndarray | None = field(default=None, repr=False)
    """P in full (dense, both triangles), if the builder kept it."""
    constraints: np.ndarray | None = field(default=None, repr=False)
    """A dense, if the builder kept it."""
    layout: QpLayout | None = field(default=None, repr=False)
    """The sparsity patterns P and A are made on, or None (exact zeros left out)."""

    @property
    def n(self) -> int:
        """Number of variables."""
        return len(self.q)

    def sparse(self) -> IkQP:
        """This QP with its CSC ``P`` and ``A`` (itself if it has them)."""
        if self.P is not None and self.A is not None:
            return self
        if self.hessian is None or self.constraints is None:
            raise ValueError("a QP without P and A needs its dense hessian and constraints")
        upper = np.triu(self.hessian)
        if self.layout is None:
            return replace(self, P=dense_to_csc(upper), A=dense_to_csc(self.constraints))
        return replace(self, P=self.layout.P.matrix(self.hessian), A=self.layout.A.matrix(self.constraints))

    def step(self, x: np.ndarray, nv: int) -> np.ndarray:
        """The full tangent step (nv,) of a solution ``x`` (zeros off the variables)."""
        dq = np.zeros(nv)
        dq[self.variables if self.variables is not None else slice(None)] = x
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
        settings.tol_gap_abs = settings.tol_gap_rel = 1e-6
        settings.tol_feas = 1e-6
        settings.iterative_refinement_enable = False
        settings.presolve_enable = False
        settings.chordal_decomposition_enable = False
        settings.max_threads = 1
        _SETTINGS_CACHE.append(settings)
    return _SETTINGS_CACHE[0]


class QpWorkspace:
    """A clarabel solver kept between QPs of the same sparsity pattern (scratch state of one
    IK solve; not shared between threads). :func:`solve_qp` updates its data in place."""

    __slots__ = ("signature", "solver")

    def __init__(self) -> None:
        self.solver: clarabel.DefaultSolver | None = None
        self.signature: tuple | None = None


def solve_qp(qp: IkQP, workspace: QpWorkspace | None = None) -> QpSolution:
    """Solve ``qp`` with clarabel. Solved (or almost solved) gives ``x``; otherwise
    ``x`` is ``None`` and ``status`` says why (``PrimalInfeasible`` ...).

    With a ``workspace`` whose solver was built for a QP of the same shape, cones and
    sparsity pattern, that solver's data are updated instead of building a new one.
    """
    inside = _inside_the_box(qp)
    if inside is not None:
        return inside
    qp = qp.sparse()
    signature = (qp.P.shape, qp.A.shape, qp.cones, qp.P.indptr.tobytes(), qp.P.indices.tobytes(),
                 qp.A.indptr.tobytes(), qp.A.indices.tobytes())
    if workspace is not None and workspace.signature == signature:
        solver = workspace.solver
        solver.update(P=qp.P.data, q=qp.q, A=qp.A.data, b=qp.b)
    else:
        cones = [clarabel.ZeroConeT(c.dim) if c.kind == "zero"
                 else clarabel.NonnegativeConeT(c.dim) for c in qp.cones]
        solver = clarabel.DefaultSolver(qp.P, qp.q, qp.A, qp.b, cones, _clarabel_settings())
        if workspace is not None:
            workspace.solver, workspace.signature = solver, signature
    solution = solver.solve()
    status = str(solution.status).split(".")[-1]
    if status in ("Solved", "AlmostSolved"):
        return QpSolution(np.asarray(solution.x), status, np.asarray(solution.z),
                          np.asarray(solution.s))
    return QpSolution(None, status)


def _inside_the_box(qp: IkQP) -> QpSolution | None:
    """The QP's optimum by one linear solve, when the only inequalities are the box on ``x``
    and the optimum of the cost under the equality rows alone (the soles) lies inside it: a
    convex QP whose inequalities do not bind has that optimum (the walking IK's steps, small
    and in mid range, nearly always). None when that does not hold (clarabel decides)."""
    if qp.lower is None or qp.upper is None or set(qp.rows) - {"soles", "box"}:
        return None
    hessian = qp.hessian if qp.hessian is not None else qp.dense_P()
    n = hessian.shape[0]
    if "soles" in qp.rows:
        equality = (qp.constraints[qp.rows["soles"]] if qp.constraints is not None
                    else qp.A[qp.rows["soles"]].toarray())
        m = equality.shape[0]
        kkt = np.zeros((n + m, n + m))
        kkt[:n, :n], kkt[:n, n:], kkt[n:, :n] = hessian, equality.T, equality
        rhs = np.concatenate([-qp.q, qp.b[qp.rows["soles"]]])
    else:
        kkt, rhs = hessian, -qp.q
    try:
        x = np.linalg.solve(kkt, rhs)[:n]
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(x)) or np.any(x < qp.lower) or np.any(x > qp.upper):
        return None
    return QpSolution(x, "Solved")


@dataclass(frozen=True, slots=True)
class SparsityPattern:
    """The entries (row, column) of a sparsity pattern in CSC order, and its CSC index arrays."""

    rows: np.ndarray
    columns: np.ndarray
    indptr: np.ndarray
    shape: tuple[int, int]

    @classmethod
    def of(cls, mask: np.ndarray) -> SparsityPattern:
        columns, rows = np.nonzero(mask.T)
        indptr = np.zeros(mask.shape[1] + 1, dtype=np.int32)
        np.cumsum(np.bincount(columns, minlength=mask.shape[1]), out=indptr[1:])
        return cls(rows.astype(np.int32), columns, indptr, mask.shape)

    def matrix(self, dense: np.ndarray) -> sp.csc_matrix:
        """The CSC matrix of ``dense``'s entries on this pattern (zeros kept)."""
        return sp.csc_matrix((dense[self.rows, self.columns], self.rows, self.indptr),
                             shape=self.shape, copy=False)


@dataclass(frozen=True, slots=True)
class QpLayout:
    """The sparsity patterns of a problem's P and A."""

    P: SparsityPattern
    A: SparsityPattern


def dense_to_csc(matrix: np.ndarray) -> sp.csc_matrix:
    """The CSC form of a dense matrix, exact zeros left out."""
    columns, rows = np.nonzero(matrix.T)
    indptr = np.zeros(matrix.shape[1] + 1, dtype=np.int32)
    np.cumsum(np.bincount(columns, minlength=matrix.shape[1]), out=indptr[1:])
    return sp.csc_matrix((matrix.T[columns, rows], rows.astype(np.int32), indptr),
                         shape=matrix.shape, copy=False)
