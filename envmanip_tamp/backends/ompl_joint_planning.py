"""Joint-space paths with OMPL's RRT-Connect, for a plain validity callable.

`plan_joint_path` plans in a box of R^d (joint angles in rad, or any coordinates the caller
scales to "rad-like" units) between a start and a goal vector, for ``is_valid(x) -> bool``,
then shortens the path with OMPL's ``PathSimplifier`` and returns plain numpy arrays: no OMPL
object outlives a call (see the library notes on OMPL 2.x).

Motions are checked by `interpolate_joints`: a straight motion from ``a`` to ``b`` is valid
when every state ``a + (b - a) k / n``, ``k = 1..n``, ``n = ceil(max_i |b_i - a_i| / max_step)``,
is valid. So consecutive checked states differ by at most ``max_step`` in *every* coordinate
(an L-infinity resolution, not OMPL's L2 fraction of the space's extent), and a caller that
resamples the returned path with `interpolate_joints` at the same ``max_step`` meets exactly
the states the planner checked along every edge it built. (A shortcut made by the simplifier
may begin or end inside an earlier edge; that piece's states are then new: callers re-check.)

Determinism: OMPL draws from its one process-wide random stream, seeded once by
`envmanip_tamp.backends.ompl_planning.seed_ompl` (called here with that module's default seed
if nothing seeded it before). RRT-Connect stops at its first exact path and the simplification
has no clock, so the same seed and the same sequence of OMPL calls in a process give the same
path; a run stopped by ``time_limit_s`` is not reproducible, one stopped by ``max_checks`` is.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import ompl.base as ob
import ompl.geometric as og

from envmanip_tamp.backends.ompl_planning import DEFAULT_SEED, SIMPLIFIERS, ompl_seed, seed_ompl, solve_within

__all__ = ["JointPlan", "interpolate_joints", "plan_joint_path"]


@dataclass(frozen=True, slots=True, eq=False)
class JointPlan:
    """What one `plan_joint_path` call found.

    Attributes:
        status: "exact" (a path to the goal), "no path" (none within the budget; an
            approximate OMPL solution counts as none), "invalid start" or "invalid goal".
        path: the (N, d) waypoints from the start to the goal (simplified if asked); None
            unless ``status == "exact"``.
        raw_path: RRT-Connect's path before simplification (None without a path): every one
            of its edges was checked state by state (see the module docstring).
        plan_time_s, simplify_time_s: wall-clock seconds spent planning and simplifying.
        checks: calls of ``is_valid`` (planning and simplification).
    """

    status: str
    path: np.ndarray | None
    raw_path: np.ndarray | None
    plan_time_s: float
    simplify_time_s: float
    checks: int

    @property
    def exact(self) -> bool:
        return self.status == "exact"


def interpolate_joints(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray,
                       max_step: float) -> np.ndarray:
    """The (n, d) states of the straight motion from ``a`` to ``b``, ``a`` excluded and ``b``
    included: ``a + (b - a) k / n`` for ``k = 1..n``, ``n = ceil(max |b - a| / max_step)`` (at
    least 1), so consecutive states differ by at most ``max_step`` in every coordinate."""
    if not max_step > 0:
        raise ValueError("max_step must be > 0")
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    delta = b - a
    n = max(1, math.ceil(float(np.max(np.abs(delta), initial=0.0)) / max_step - 1e-9))
    t = np.arange(1, n + 1, dtype=float)[:, None] / n
    out = a + t * delta
    out[-1] = b
    return out


class _MotionValidator(ob.MotionValidator):
    """OMPL motion checks by `interpolate_joints` (one Python call per motion)."""

    def __init__(self, si: ob.SpaceInformation, dimension: int,
                 motion_valid: Callable[[np.ndarray, np.ndarray], bool]) -> None:
        super().__init__(si)
        self._d = dimension
        self._motion_valid = motion_valid

    def checkMotion(self, a: ob.State, b: ob.State) -> bool:
        d = self._d
        return bool(self._motion_valid(np.array(a[0:d]), np.array(b[0:d])))


def plan_joint_path(
    is_valid: Callable[[np.ndarray], bool],
    start: Sequence[float] | np.ndarray,
    goal: Sequence[float] | np.ndarray,
    lower: Sequence[float] | np.ndarray,
    upper: Sequence[float] | np.ndarray,
    *,
    max_step: float = 0.1,
    time_limit_s: float = 1.0,
    max_checks: int | None = None,
    range_: float | None = None,
    simplify: str = "shortcut",
    simplify_time_s: float = 0.25,
) -> JointPlan:
    """Plan a path from ``start`` to ``goal`` in the box ``[lower, upper]`` with RRT-Connect.

    Args:
        is_valid: ``is_valid(x)`` for a state ``x`` (d,) is True where the robot may be; it
            must return a Python-convertible truth value (it is wrapped in ``bool``).
        start, goal: the end states (d,), inside the box.
        lower, upper: the box (d,) each, ``lower < upper`` in every coordinate.
        max_step: the largest change of any coordinate between two checked states of a
            motion (see the module docstring), in the coordinates' units (rad for joints).
        time_limit_s: wall-clock seconds for planning (the clock starts at the planning step).
        max_checks: stop planning after this many validity checks (reproducible, unlike the
            clock); None for no such limit.
        range_: RRT-Connect's extension step (L2 distance in the state coordinates); None for
            OMPL's default (a fifth of the box's diagonal).
        simplify: a name in `envmanip_tamp.backends.ompl_planning.SIMPLIFIERS`.
        simplify_time_s: wall-clock cap (s) on the "full" simplification.

    Returns:
        A `JointPlan`; ``plan.path`` is None unless a path was found.
    """
    if simplify not in SIMPLIFIERS:
        raise ValueError(f"unknown path simplification {simplify!r}; known: {', '.join(SIMPLIFIERS)}")
    if not max_step > 0:
        raise ValueError("max_step must be > 0")
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    d = len(start)
    if not (start.shape == goal.shape == lower.shape == upper.shape == (d,)) or d == 0:
        raise ValueError("start, goal, lower and upper must be vectors of the same length >= 1")
    if not np.all(lower < upper):
        raise ValueError("the box needs lower < upper in every coordinate")
    checks = 0

    def checked(x: np.ndarray) -> bool:
        nonlocal checks
        checks += 1
        return bool(is_valid(x))

    def fail(status: str) -> JointPlan:
        return JointPlan(status, None, None, 0.0, 0.0, checks)

    inside = (lambda x: bool(np.all(x >= lower) and np.all(x <= upper)))
    if not inside(start) or not checked(start):
        return fail("invalid start")
    if not inside(goal) or not checked(goal):
        return fail("invalid goal")
    if ompl_seed() is None:
        seed_ompl(DEFAULT_SEED)
    return _solve(checked, lambda: checks, start, goal, lower, upper, max_step, time_limit_s,
                  max_checks, range_, simplify, simplify_time_s)


def _solve(checked: Callable[[np.ndarray], bool], count: Callable[[], int], start: np.ndarray,
           goal: np.ndarray, lower: np.ndarray, upper: np.ndarray, max_step: float,
           time_limit_s: float, max_checks: int | None, range_: float | None, simplify: str,
           simplify_time_s: float) -> JointPlan:
    """The OMPL part of `plan_joint_path`; every OMPL object lives and dies inside this call."""
    d = len(start)
    space = ob.RealVectorStateSpace(d)
    bounds = ob.RealVectorBounds(d)
    for i in range(d):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: checked(np.array(s[0:d])))

    def motion_valid(a: np.ndarray, b: np.ndarray) -> bool:
        return all(checked(x) for x in interpolate_joints(a, b, max_step))

    validator = _MotionValidator(si, d, motion_valid)
    si.setMotionValidator(validator)
    si.setup()

    pdef = ob.ProblemDefinition(si)
    s0 = space.allocState()
    s0[0:d] = [float(v) for v in start]
    pdef.addStartState(s0)
    g = space.allocState()
    g[0:d] = [float(v) for v in goal]
    target = ob.GoalState(si)
    target.setState(g)
    target.setThreshold(1e-9)
    pdef.setGoal(target)

    planner = og.RRTConnect(si)
    if range_ is not None:
        planner.setRange(float(range_))
    planner.setProblemDefinition(pdef)
    planner.setup()

    plan_time = solve_within(planner, count, time_limit_s, max_checks)
    if not pdef.hasExactSolution():
        return JointPlan("no path", None, None, plan_time, 0.0, count())
    path = pdef.getSolutionPath()
    raw = _path_array(path, d)
    simplify_time = 0.0
    result = raw.copy()
    if simplify != "none" and path.getStateCount() > 2:
        t1 = time.perf_counter()
        SIMPLIFIERS[simplify](og.PathSimplifier(si, target), path, float(simplify_time_s))
        simplify_time = time.perf_counter() - t1
        result = _path_array(path, d)
    # The simplifier keeps the end states, but write them back exactly.
    result[0], result[-1] = start, goal
    raw[0], raw[-1] = start, goal
    return JointPlan("exact", result, raw, plan_time, simplify_time, count())


def _path_array(path: og.PathGeometric, d: int) -> np.ndarray:
    return np.array([s[0:d] for s in path.getStates()], dtype=float).reshape(-1, d)
