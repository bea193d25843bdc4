"""Walking paths in the robot's (x, y, theta) space with OMPL: the only module importing ompl.

`plan_se2` plans a holonomic path in SE(2) (the robot may walk forwards, sideways and turn on
the spot) between a start pose and one or several goal poses, for a plain validity callable
``is_valid(x, y, yaw) -> bool``, and returns plain numpy arrays: no OMPL object outlives a call.

Distances in SE(2) are ``|dxy| + heading_weight_m * |dyaw|`` (m). With ``heading_weight_m`` the
radius of the robot's footprint (the distance from its centre to a corner), a distance bounds how
far any point of the footprint moves, so ``validity_resolution_m`` is the largest distance (m) any
footprint point travels between two checked poses of a motion.

Determinism. OMPL has one process-wide random seed: `seed_ompl` must run once per process before
any OMPL object exists; later seeding is ignored by OMPL (it keeps the first seed), and every
planner, sampler and simplifier draws its own seed from that stream when it is built. Hence a
call's result is a function of the process seed *and of the OMPL objects built before it*: the
same seed and the same sequence of calls give the same paths. A planner run stopped by its wall
clock (``time_limit_s``) is not reproducible; one stopped by its exact solution (RRT-Connect) or
by ``max_checks`` (a count of validity checks) is. `plan_se2` seeds OMPL with `DEFAULT_SEED` if
`seed_ompl` was not called first.

OMPL's console output is switched off (the library never prints); statuses are returned instead.
"""

from __future__ import annotations

import itertools
import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

from envmanip_tamp.world.se2 import wrap_angle

_LOG = logging.getLogger(__name__)

SE2Pose = tuple[float, float, float]
"""A pose ``(x, y, yaw)``: metres, metres, radians."""
Bounds2D = tuple[tuple[float, float], tuple[float, float]]
"""``((xmin, ymin), (xmax, ymax))`` in metres."""

DEFAULT_SEED = 1
"""The OMPL seed used when `plan_se2` runs before `seed_ompl` was called."""
LOG_LEVELS = {"none": ou.LOG_NONE, "error": ou.LOG_ERROR, "warn": ou.LOG_WARN,
              "info": ou.LOG_INFO, "debug": ou.LOG_DEBUG}
"""Names of OMPL's log levels, for `seed_ompl`."""

_state: dict[str, int | None] = {"seed": None}


def _ompl_seed(seed: int) -> int:
    # OMPL rejects 0 and takes an unsigned 32-bit seed.
    return int(seed) % 0xFFFFFFFF + 1


def seed_ompl(seed: int, *, log_level: str = "none") -> int:
    """Seed OMPL's process-wide random number generator; returns the seed in effect.

    Call once per process, before any planning (the CLI does, with the run's seed; a worker
    process does on start). Calling again with the same seed is a no-op. OMPL cannot be
    re-seeded once it has produced random numbers: a later call with another seed is ignored
    (it logs a warning) and the first seed stays in effect, which is what is returned.

    Args:
        seed: any integer; OMPL receives ``seed mod (2**32 - 1) + 1`` (it rejects 0).
        log_level: OMPL's console output, one of `LOG_LEVELS` (default "none": silent).
    """
    if log_level not in LOG_LEVELS:
        raise ValueError(f"unknown OMPL log level {log_level!r}; known: {', '.join(LOG_LEVELS)}")
    ou.setLogLevel(LOG_LEVELS[log_level])
    current = _state["seed"]
    if current is not None:
        if current != int(seed):
            _LOG.warning("OMPL is already seeded with %d in this process; seed %d ignored", current, seed)
        return int(current)
    ou.RNG.setSeed(_ompl_seed(seed))
    _state["seed"] = int(seed)
    return int(seed)


def ompl_seed() -> int | None:
    """The seed given to `seed_ompl` in this process, or None before any seeding."""
    return _state["seed"]


def _ensure_seeded() -> None:
    if _state["seed"] is None:
        seed_ompl(DEFAULT_SEED)


@dataclass(frozen=True, slots=True)
class PlannerInfo:
    """A registered SE(2) planner: its OMPL factory, and whether it optimises path length
    (then it runs until its time or check budget is spent and returns the best path)."""

    name: str
    factory: Callable[[ob.SpaceInformation], ob.Planner]
    optimizing: bool
    summary: str


SE2_PLANNERS: dict[str, PlannerInfo] = {
    "rrtconnect": PlannerInfo("rrtconnect", og.RRTConnect, False,
                              "bidirectional RRT (Kuffner & LaValle 2000); stops at the first path"),
    "rrt": PlannerInfo("rrt", og.RRT, False, "single-tree RRT; stops at the first path"),
    "rrtstar": PlannerInfo("rrtstar", og.RRTstar, True, "asymptotically optimal RRT*"),
    "informedrrtstar": PlannerInfo("informedrrtstar", og.InformedRRTstar, True,
                                   "RRT* sampling the informed ellipse once a path is known"),
    "bitstar": PlannerInfo("bitstar", og.BITstar, True, "batch informed trees (BIT*)"),
    "aorrtc": PlannerInfo("aorrtc", og.AORRTC, True, "asymptotically optimal RRT-Connect (AORRTC)"),
}
"""The path planners `plan_se2` knows, by name. Planners that grow their roadmap in a thread of
their own (OMPL's PRM family) are left out: their thread calls the Python validity checker
while the planning thread holds the GIL and OMPL's roadmap lock, which can deadlock."""


def _shortcut(simplifier: og.PathSimplifier, path: og.PathGeometric, _time_s: float) -> None:
    simplifier.reduceVertices(path)
    simplifier.partialShortcutPath(path)
    simplifier.partialShortcutPath(path)
    simplifier.reduceVertices(path)


SIMPLIFIERS: dict[str, Callable[[og.PathSimplifier, og.PathGeometric, float], object]] = {
    "none": lambda simplifier, path, time_s: None,
    "shortcut": _shortcut,
    "full": lambda simplifier, path, time_s: simplifier.simplify(path, time_s),
}
"""Path simplifications by name. "shortcut": OMPL's vertex reduction and two rounds of
partial shortcuts (a few ms; within a few per cent of "full"); "full": OMPL's complete
``simplify`` (shortcuts, B-spline smoothing, vertex reduction until no progress; tens of ms);
"none": the planner's path as it is. Each ends by itself (no clock), so it is reproducible."""


def planner_info(name: str) -> PlannerInfo:
    """The registered planner ``name``; raises ValueError listing the known names."""
    try:
        return SE2_PLANNERS[name]
    except KeyError:
        known = ", ".join(sorted(SE2_PLANNERS))
        raise ValueError(f"unknown SE(2) planner {name!r}; known: {known}") from None


@dataclass(frozen=True, slots=True, eq=False)
class SE2Plan:
    """What one `plan_se2` call found.

    Attributes:
        status: "exact" (a path reaching a goal pose), "no path" (none within the budget; an
            approximate OMPL solution counts as none), "invalid start", "invalid goal" (no goal
            pose is valid).
        path: the (N, 3) waypoints ``(x, y, yaw)`` (m, m, rad in [-pi, pi]) from the start to a
            goal pose, simplified if asked; None unless ``status == "exact"``.
        raw_path: the planner's path before simplification (None without a path).
        goal_index: which of the goal poses the path ends at (-1 without a path).
        planner: the planner's registry name.
        plan_time_s, simplify_time_s: wall-clock seconds spent planning and simplifying.
        checks: validity checks made (planning and simplification), counting a call of
            ``motion_valid`` as one.
    """

    status: str
    path: np.ndarray | None
    raw_path: np.ndarray | None
    goal_index: int
    planner: str
    plan_time_s: float
    simplify_time_s: float
    checks: int

    @property
    def exact(self) -> bool:
        return self.status == "exact"


def _path_array(path: og.PathGeometric) -> np.ndarray:
    return np.array([[s.getX(), s.getY(), s.getYaw()] for s in path.getStates()], dtype=float)


def _nearest_goal(end: np.ndarray, goals: np.ndarray) -> int:
    d = np.hypot(goals[:, 0] - end[0], goals[:, 1] - end[1])
    dyaw = np.abs(wrap_angle(goals[:, 2] - end[2]))
    return int(np.argmin(d + dyaw))


def plan_se2(
    is_valid: Callable[[float, float, float], bool],
    start: Sequence[float],
    goals: Sequence[Sequence[float]],
    bounds: Bounds2D,
    *,
    planner: str = "rrtconnect",
    time_limit_s: float = 1.0,
    max_checks: int | None = None,
    validity_resolution_m: float = 0.02,
    heading_weight_m: float = 0.5,
    range_m: float | None = None,
    simplify: str = "shortcut",
    simplify_time_s: float = 0.25,
    motion_valid: Callable[[SE2Pose, SE2Pose], bool] | None = None,
) -> SE2Plan:
    """Plan a collision-free SE(2) path from ``start`` to any of ``goals``.

    Args:
        is_valid: ``is_valid(x, y, yaw)`` (m, m, rad) is True where the robot may stand.
        start: the start pose ``(x, y, yaw)``.
        goals: one or several goal poses ``(x, y, yaw)``; the path ends exactly at one of them
            (a goal *region* is given as poses sampled in it).
        bounds: the rectangle the robot's centre stays in, ``((xmin, ymin), (xmax, ymax))`` m.
        planner: a name in `SE2_PLANNERS`.
        time_limit_s: wall-clock seconds for planning (the clock starts at this call's
            planning step, after setup).
        max_checks: stop planning after this many validity checks (reproducible, unlike the
            clock); None for no such limit.
        validity_resolution_m: the largest SE(2) distance (m) between two checked poses of a
            motion (see the module docstring).
        heading_weight_m: metres one radian of turning counts in SE(2) distances.
        range_m: the planner's extension step (m, SE(2) distance); None for OMPL's default.
        simplify: a name in `SIMPLIFIERS`: how OMPL's PathSimplifier shortens the path.
        simplify_time_s: wall-clock cap (s) on the "full" simplification (it normally ends by
            itself; hitting the cap makes the result depend on the machine's speed).
        motion_valid: optional ``motion_valid(a, b)``: whether the straight SE(2) motion
            between poses ``a`` and ``b`` (heading turning the short way; ``a`` is known to be
            valid) is valid, checked at least as finely as ``validity_resolution_m``. It
            replaces OMPL's pose-by-pose motion checks (one Python call a motion instead of
            one a pose) and must agree with ``is_valid``; see `envmanip_tamp.world.se2.interpolate_se2`. With it,
            every move of the returned path passes ``motion_valid`` (a simplified path that
            does not is replaced by the planner's own).

    Returns:
        An `SE2Plan`; ``plan.path`` is None unless a path was found.
    """
    info = planner_info(planner)
    if simplify not in SIMPLIFIERS:
        raise ValueError(f"unknown path simplification {simplify!r}; known: {', '.join(SIMPLIFIERS)}")
    if validity_resolution_m <= 0 or heading_weight_m <= 0:
        raise ValueError("validity_resolution_m and heading_weight_m must be > 0")
    goal_array = np.array([[float(g[0]), float(g[1]), wrap_angle(g[2])] for g in goals], dtype=float)
    goal_array = goal_array.reshape(-1, 3)
    if len(goal_array) == 0:
        raise ValueError("plan_se2 needs at least one goal pose")
    sx, sy, syaw = float(start[0]), float(start[1]), wrap_angle(start[2])
    checks = 0
    motions = 0

    def checked(x: float, y: float, yaw: float) -> bool:
        nonlocal checks
        checks += 1
        return bool(is_valid(x, y, yaw))

    def fail(status: str) -> SE2Plan:
        return SE2Plan(status, None, None, -1, info.name, 0.0, 0.0, checks)

    if not checked(sx, sy, syaw):
        return fail("invalid start")
    valid_goals = [i for i, g in enumerate(goal_array) if checked(g[0], g[1], g[2])]
    if not valid_goals:
        return fail("invalid goal")
    _ensure_seeded()
    batch = None
    if motion_valid is not None:
        def batch(a: SE2Pose, b: SE2Pose) -> bool:
            nonlocal motions
            motions += 1
            return bool(motion_valid(a, b))

    return _solve(info, checked, batch, (sx, sy, syaw), goal_array, valid_goals, bounds, time_limit_s,
                  max_checks, validity_resolution_m, heading_weight_m, range_m, simplify, simplify_time_s,
                  lambda: checks + motions)


class _CallableMotionValidator(ob.MotionValidator):
    """An OMPL motion validator calling ``motion_valid(a, b)`` with the poses as tuples."""

    def __init__(self, si: ob.SpaceInformation, motion_valid: Callable[[SE2Pose, SE2Pose], bool]) -> None:
        super().__init__(si)
        self._motion_valid = motion_valid

    def checkMotion(self, a: ob.State, b: ob.State) -> bool:
        return self._motion_valid((a.getX(), a.getY(), a.getYaw()), (b.getX(), b.getY(), b.getYaw()))


def solve_within(planner: ob.Planner, count: Callable[[], int], time_limit_s: float,
                 max_checks: int | None) -> float:
    """Run a set-up planner until it solves, ``time_limit_s`` wall-clock seconds pass, or
    ``count()`` (validity checks so far) grows by ``max_checks``; returns the seconds taken.

    Stopping on a check count rather than on time is what makes runs reproducible."""
    start_checks = count()
    t0 = time.perf_counter()
    deadline = t0 + max(float(time_limit_s), 0.0)
    limit = None if max_checks is None else start_checks + int(max_checks)
    ptc = ob.PlannerTerminationCondition(
        lambda: time.perf_counter() >= deadline or (limit is not None and count() >= limit))
    planner.solve(ptc)
    return time.perf_counter() - t0


def _solve(
    info: PlannerInfo,
    checked: Callable[[float, float, float], bool],
    batch: Callable[[SE2Pose, SE2Pose], bool] | None,
    start: SE2Pose,
    goal_array: np.ndarray,
    valid_goals: list[int],
    bounds: Bounds2D,
    time_limit_s: float,
    max_checks: int | None,
    resolution: float,
    heading_weight: float,
    range_m: float | None,
    simplify: str,
    simplify_time_s: float,
    count: Callable[[], int],
) -> SE2Plan:
    """The OMPL part of `plan_se2`; every OMPL object lives and dies inside this call."""
    space = ob.SE2StateSpace()
    rv_bounds = ob.RealVectorBounds(2)
    (xmin, ymin), (xmax, ymax) = bounds
    rv_bounds.setLow(0, float(xmin))
    rv_bounds.setLow(1, float(ymin))
    rv_bounds.setHigh(0, float(xmax))
    rv_bounds.setHigh(1, float(ymax))
    space.setBounds(rv_bounds)
    space.setSubspaceWeight(1, float(heading_weight))
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: checked(s.getX(), s.getY(), s.getYaw()))
    si.setStateValidityCheckingResolution(min(1.0, resolution / space.getMaximumExtent()))
    validator = None
    if batch is not None:
        validator = _CallableMotionValidator(si, batch)
        si.setMotionValidator(validator)
    si.setup()

    pdef = ob.ProblemDefinition(si)
    s0 = space.allocState()
    s0.setX(start[0])
    s0.setY(start[1])
    s0.setYaw(start[2])
    pdef.addStartState(s0)
    goal = ob.GoalStates(si)
    for i in valid_goals:
        g = space.allocState()
        g.setX(float(goal_array[i, 0]))
        g.setY(float(goal_array[i, 1]))
        g.setYaw(float(goal_array[i, 2]))
        goal.addState(g)
    goal.setThreshold(1e-9)
    pdef.setGoal(goal)
    if info.optimizing:
        pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))

    planner = info.factory(si)
    if range_m is not None and hasattr(planner, "setRange"):
        planner.setRange(float(range_m))
    planner.setProblemDefinition(pdef)
    planner.setup()

    plan_time = solve_within(planner, count, time_limit_s, max_checks)
    if not pdef.hasExactSolution():
        return SE2Plan("no path", None, None, -1, info.name, plan_time, 0.0, count())
    path = pdef.getSolutionPath()
    raw = _path_array(path)
    simplify_time = 0.0
    if simplify != "none" and path.getStateCount() > 2:
        t1 = time.perf_counter()
        SIMPLIFIERS[simplify](og.PathSimplifier(si, goal), path, float(simplify_time_s))
        simplify_time = time.perf_counter() - t1
        result = _path_array(path)
    else:
        result = raw.copy()
    if batch is not None:
        # OMPL's partial shortcuts make new states checked pose by pose at OMPL's own sample
        # points, not by ``motion_valid``: certify the result along its direction, else fall
        # back to the planner's path (its edges went through ``motion_valid``), else no path
        def certified(p: np.ndarray) -> bool:
            return all(batch(tuple(a), tuple(b)) for a, b in itertools.pairwise(p))

        if not certified(result):
            result = raw.copy()
            if not certified(result):
                return SE2Plan("no path", None, None, -1, info.name, plan_time, simplify_time, count())
    return SE2Plan("exact", result, raw, _nearest_goal(result[-1], goal_array), info.name,
                   plan_time, simplify_time, count())
