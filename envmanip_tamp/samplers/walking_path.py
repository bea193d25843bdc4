"""Walking paths of the robot in its (x, y, theta) space (paper VI-B) and the proof of none.

The robot is its walking footprint, a ``length`` (along the heading) x ``width`` rectangle
centred on its floor pose; it walks holonomically: forwards, sideways (so it passes gaps
narrower than its width) and turning on the spot. `sample_walking_path`:

1. checks the start and the goal poses, then the straight walk to the goal;
2. with the default planner, `LATTICE`, searches the configuration lattice
   (`envmanip_tamp.samplers.walking_lattice`: the conservative grid of the walking space,
   shortest paths by weighted A*), complete at the grid's resolution; if the conservative
   grid holds no path and the inscribed disc can pass at all (`disk_reachability`), the
   lattice again with the passages the grid closes checked exactly; then the complete check
   (`envmanip_tamp.samplers.walking_proof.path_exists_proof`), which may prove that no path
   exists (``PROVEN_NO_PATH``); then RRT-Connect;
3. with an OMPL planner (or after the lattice), plans with OMPL
   (`envmanip_tamp.backends.ompl_planning`) and shortcuts the path: first on the clearance
   field alone, then with collision queries near obstacles, restarting the planner on a fresh
   tree with a doubled check budget after each failed run;
4. certifies the result (`WalkingValidity.motion_certified`: from each checked pose the
   next is as far as that pose's clearance allows, so no footprint point can touch an
   obstacle in between); a path that fails is never returned; a certified path is smoothed
   (`smoothed`, `pulled_taut`: waypoints a certified straight move can skip are left out).

Goals and paths are values of `envmanip_tamp.samplers.walks`; the world is a small
`WalkingWorld` protocol: `FclWalkingWorld` adapts the FCL backend, `FootprintWalkingWorld` is
an exact pure-Python world for tests. Validity checks go through `WalkingValidity`, which
decides most of them from a cached clearance field and asks the world only about poses close
to obstacles.

Determinism: the lattice draws nothing at random. Goal poses in a region are drawn from the
caller's ``rng``; OMPL draws from its process-wide seed
(`envmanip_tamp.backends.ompl_planning.seed_ompl`; OMPL 2 cannot be re-seeded per call), so
the same seed and the same sequence of calls give the same paths. Searches stop after counts
(expansions, validity checks), not after a time, so they are reproducible; only the
wall-clock limit (``budget.time_s``, a safety net, and the run's deadline) can cut one short.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.backends.ompl_planning import plan_se2
from envmanip_tamp.samplers.base import Budget, Failure, Outcome, TimeLimitReached
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.samplers.walk_planner_names import LATTICE, walk_planners
from envmanip_tamp.samplers.walking_cache import WalkingCache
from envmanip_tamp.samplers.walking_lattice import (
    EXACT_EXPANSIONS,
    LATTICE_HEADINGS,
    LATTICE_RESOLUTION,
    lattice_walk,
    merge_runs,
)
from envmanip_tamp.samplers.walking_lattice_grid import IncrementalGrid
from envmanip_tamp.samplers.walking_proof import (
    PROOF_END_RADIUS,
    PROOF_HEADINGS,
    PROOF_RESOLUTION,
    PathProof,
    _as_region,
    _cached_proof,
    path_exists_proof,
)
from envmanip_tamp.samplers.walking_world import (
    CHECK_STEP,
    FclWalkingWorld,
    FootprintWalkingWorld,
    WalkingValidity,
    WalkingWorld,
    disk_reachability,
)
from envmanip_tamp.samplers.walks import Goal, GoalRegion, WalkingPath, check_path, densify
from envmanip_tamp.world.shapes import Pose2D, wrap_angle

__all__ = [
    "CHECK_STEP",
    "LATTICE",
    "PROOF_END_RADIUS",
    "PROOF_HEADINGS",
    "PROOF_RESOLUTION",
    "FclWalkingWorld",
    "FootprintWalkingWorld",
    "Goal",
    "GoalRegion",
    "PathProof",
    "WalkingCache",
    "WalkingPath",
    "WalkingValidity",
    "WalkingWorld",
    "check_path",
    "densify",
    "path_exists_proof",
    "pulled_taut",
    "sample_walking_path",
    "walk_planners",
]

log = logging.getLogger(__name__)
FIRST_ATTEMPT_CHECKS = 2000
"""Validity checks (pose or motion checks) of the first planner run with collision queries;
each further run, on a fresh tree, gets twice as many as the one before (restarts cut the
heavy tail of RRT-Connect's run time)."""
STRICT_CHECKS = 4000
"""Validity checks of each planner run on the clearance field alone (cheap ones)."""
STRICT_ATTEMPTS = 2
"""Planner runs on the clearance field alone (`WalkingValidity.strict`) before those that
ask the world about poses close to obstacles."""
PROVE_AFTER_ATTEMPTS = 2
"""Failed planner runs with collision checks after which the complete check is consulted."""
PLANNER_RANGE = 1.0
"""The planner's extension step (m, SE(2) distance)."""
WALKING_BUDGET = Budget(attempts=8, time_s=1.0)
"""Default budget of `sample_walking_path`."""
GOAL_CANDIDATES = 12
"""Goal poses sampled in a goal region and handed to the planner."""



# --- the sampler --------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _LatticeFound:
    path: np.ndarray | None
    how: str
    stopped: bool = False


def _lattice_walk(world: WalkingWorld, start: Pose2D, goals: Sequence[Pose2D], validity: WalkingValidity,
                  cache: WalkingCache | None, budget: Budget, ignore: frozenset[str], exact: bool,
                  deadline: float) -> _LatticeFound:
    """The shortest lattice path (``exact``: narrow passages checked exactly), merged and pulled
    taut, certified; or why there is none. ``deadline``: the sampler call's (its budget's
    ``time_s`` from the call's start, or the hard deadline)."""
    spec = GridSpec(LATTICE_RESOLUTION, LATTICE_HEADINGS, *map(tuple, world.bounds))
    lattice = (cache.lattice(world, spec, deadline=budget.stop_at) if cache is not None else
               IncrementalGrid(spec, world.footprint, world.fixed_footprints(), world.movable_footprints(),
                               deadline=budget.stop_at))
    present = world.movable_footprints(ignore=ignore)

    def certified(a: Pose2D, b: Pose2D) -> bool:
        return validity.motion_certified(a.as_tuple(), b.as_tuple())

    def sampled(a: Pose2D, b: Pose2D) -> bool:
        return validity.motion_valid(a.as_tuple(), b.as_tuple())

    # the exact search checks its moves by samples first (mostly decided by the clearance field,
    # cheap); only if the path it finds fails certification is it searched again certifying each
    # move (a sampled move may graze an obstacle between its samples)
    tiers = (sampled, certified) if exact else (certified,)
    what = "no search"
    for joins in tiers:
        found = lattice_walk(lattice, present, start, goals, joins=joins, deadline=deadline,
                             field=validity.filter.field if exact else None,
                             radius=min(world.footprint) / 2.0 - world.tolerance,
                             max_expansions=EXACT_EXPANSIONS if exact else None)
        what = f"{found.expansions} expansions on {found.scope}"
        if found.path is None:
            return _LatticeFound(None, f"no lattice path ({what})", found.stopped)
        merged = merge_runs(found.path)
        for path, how in ((smoothed(validity, merged), "smoothed"), (merged, "as searched")):
            if validity.path_certified(path):
                return _LatticeFound(path, f"shortest lattice path, {how} ({what})")
    return _LatticeFound(None, f"the lattice path failed certification ({what})")


PULL_TRIES = 8
"""Farther waypoints tried per waypoint when a certified path is pulled taut."""


SMOOTHING_STEPS = (0.25, 0.10)
"""Spacing (m) of the points a pulled-taut path is resampled at before each further pull."""


def smoothed(validity: WalkingValidity, path: np.ndarray) -> np.ndarray:
    """A certified ``path`` pulled taut (`pulled_taut`), then resampled every
    `SMOOTHING_STEPS` metres and pulled taut again, so that corners are cut between waypoints
    too (a lattice path's corners lie on cell centres). Certified, never longer, deterministic."""
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    out = pulled_taut(validity, path)
    for step in SMOOTHING_STEPS:
        out = pulled_taut(validity, densify(out, step_m=step, radius_m=0.0))
    out = out.copy()
    out[0], out[-1] = path[0], path[-1]  # the ends exactly (resampling rounds them in the last bit)
    return out


def pulled_taut(validity: WalkingValidity, path: np.ndarray) -> np.ndarray:
    """A certified (N, 3) ``path`` with the waypoints it can skip left out: from each kept
    waypoint, the farthest of up to `PULL_TRIES` later ones (evenly spread, the last
    first) that a certified straight motion reaches is kept next. The result is certified
    (every move is a certified motion) and never longer; it has no random choice."""
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    if len(path) <= 2:
        return path
    kept = [0]
    i = 0
    last = len(path) - 1
    while i < last:
        farther = np.unique(np.linspace(i + 2, last, PULL_TRIES).round().astype(int))[::-1] if i + 2 <= last else ()
        # the sampled check first (mostly decided by the clearance field): a blocked candidate
        # fails it at once, while certifying it would creep along the obstacle first
        nxt = next((int(j) for j in farther
                    if validity.motion_valid(path[i], path[j]) and validity.motion_certified(path[i], path[j])), i + 1)
        kept.append(nxt)
        i = nxt
    return path[kept]


def sample_walking_path(
    world: WalkingWorld,
    start: Pose2D,
    goal: Goal,
    *,
    rng: np.random.Generator,
    budget: Budget = WALKING_BUDGET,
    ignore: Collection[str] = (),
    planner: str = LATTICE,
    cache: WalkingCache | None = None,
    prove: bool = True,
    step_m: float = CHECK_STEP,
) -> Outcome[WalkingPath]:
    """A collision-free walking path from ``start`` to ``goal`` (a pose, or a `GoalRegion`)
    with the objects ``ignore`` absent.

    Args:
        world: the `WalkingWorld`.
        rng: draws the goal poses tried in a goal region.
        budget: ``attempts`` planner runs at most (see `FIRST_ATTEMPT_CHECKS`); ``time_s``
            wall-clock seconds for planning (the complete check, when it runs, comes on top).
        planner: `LATTICE` (the shortest path on the configuration lattice; where the lattice
            has none and the complete check does not rule a walk out, RRT-Connect looks for
            it), or a name in `envmanip_tamp.backends.ompl_planning.SE2_PLANNERS`.
        cache: clearance fields and grids shared between calls (see `WalkingCache`).
        prove: run the complete check when planning fails.
        step_m: the planner's motion check step (m, SE(2) distance); the returned path is
            certified collision-free between its checked poses, not only at them.

    Returns:
        The path (its waypoints start at ``start`` and end in the goal region), or a failure:
        ``COLLISION`` (the start collides), ``PROVEN_NO_PATH`` (with the proof's statement in
        the detail), ``NO_PATH`` (the budget ran out; the grid did not rule a path out),
        ``BUDGET`` (the budget's hard deadline, `Budget.stop_at`, passed first).
    """
    if budget.expired():
        return Outcome.fail(Failure.BUDGET, "time limit reached before planning a walk")
    try:
        return _sample_walking_path(world, start, goal, rng=rng, budget=budget, ignore=ignore, planner=planner,
                                    cache=cache, prove=prove, step_m=step_m)
    except TimeLimitReached as stop:
        return Outcome.fail(Failure.BUDGET, str(stop))


def _sample_walking_path(world: WalkingWorld, start: Pose2D, goal: Goal, *, rng: np.random.Generator,
                         budget: Budget, ignore: Collection[str], planner: str, cache: WalkingCache | None,
                         prove: bool, step_m: float) -> Outcome[WalkingPath]:
    search = _WalkSearch(world, start, goal, budget=budget, ignore=ignore, cache=cache, prove=prove)
    validity = search.validity
    if not validity(start.x, start.y, start.yaw):
        return search.failed(Failure.COLLISION, "the robot collides at the start pose")
    candidates = search.candidates(goal, rng)
    goals = [g for g in candidates if validity(g.x, g.y, g.yaw)]
    cached = _cached_proof(world, start, search.region, search.ignore, cache) if prove else None
    if cached is not None and cached.no_path:
        return search.failed(Failure.PROVEN_NO_PATH, cached.detail)
    if not goals:
        proof = cached or (search.prove_now() if prove else None)
        if proof is not None and proof.no_path:
            return search.failed(Failure.PROVEN_NO_PATH, proof.detail)
        return search.failed(Failure.NO_PATH, f"none of {len(candidates)} goal poses tried is collision-free")
    straight = np.array([start.as_tuple(), goals[0].as_tuple()])
    if validity.path_valid(straight, step_m) and validity.path_certified(straight):
        return search.done(straight, "straight walk")
    search.proof = cached
    if planner == LATTICE:
        found = search.on_lattice(goals)
        if found is not None:
            return found
        planner = "rrtconnect"
    return search.with_planner(goals, planner, step_m)


class _WalkSearch:
    """One call of `sample_walking_path`: its inputs, the validity checks, the complete check's
    proof once made (`proof`), and the stages after the straight walk: the lattice
    (`on_lattice`) and an OMPL planner (`with_planner`)."""

    def __init__(self, world: WalkingWorld, start: Pose2D, goal: Goal, *, budget: Budget,
                 ignore: Collection[str], cache: WalkingCache | None, prove: bool) -> None:
        self.t0 = time.perf_counter()
        self.world, self.start, self.budget, self.cache, self.prove = world, start, budget, cache, prove
        self.deadline = budget.deadline()
        self.ignore = frozenset(ignore)
        self.region = _as_region(goal)
        self.validity = WalkingValidity(world, self.ignore, cache=cache)
        self.proof: PathProof | None = None

    def prove_now(self) -> PathProof:
        return path_exists_proof(self.world, self.start, self.region, ignore=self.ignore, cache=self.cache,
                                 deadline=self.budget.stop_at)

    def failed(self, failure: Failure, detail: str) -> Outcome[WalkingPath]:
        return Outcome.fail(failure, f"{detail} [{self.validity.checks} checks, "
                                     f"{time.perf_counter() - self.t0:.3f} s]")

    def done(self, path: np.ndarray, how: str) -> Outcome[WalkingPath]:
        return Outcome(WalkingPath.from_array(path),
                       detail=f"{how} [{self.validity.checks} checks, {time.perf_counter() - self.t0:.3f} s]")

    def candidates(self, goal: Goal, rng: np.random.Generator) -> list[Pose2D]:
        """The goal poses to try: the goal itself when it is one pose, else a sample of its region."""
        region = self.region
        if isinstance(goal, Pose2D) or (region.position_tolerance == 0.0 and region.yaw is not None):
            return [Pose2D(region.x, region.y, wrap_angle(region.yaw if region.yaw is not None else 0.0))]
        return region.candidates(rng, GOAL_CANDIDATES, prefer_yaw=self.start.yaw)

    def _prove_once(self) -> Outcome[WalkingPath] | None:
        """Run the complete check if it is asked for and has not run; its failure if it proves
        that no walk exists."""
        if self.prove and self.proof is None:
            self.proof = self.prove_now()
            if self.proof.no_path:
                return self.failed(Failure.PROVEN_NO_PATH, self.proof.detail)
        return None

    def on_lattice(self, goals: list[Pose2D]) -> Outcome[WalkingPath] | None:
        """The conservative lattice; if it holds no path on the whole floor (and the inscribed
        disc can pass), the lattice with the passages the conservative grid closes checked
        exactly; then the complete check, which may prove that no walk exists. None: go on
        with RRT-Connect."""
        world, start, budget = self.world, self.start, self.budget
        for exact in (False, True):
            found = _lattice_walk(world, start, goals, self.validity, self.cache, budget, self.ignore, exact,
                                  self.deadline)
            if found.path is not None:
                return self.done(found.path, found.how)
            log.debug("walk %s -> %s: %s", start, goals[0], found.how)
            if budget.expired():
                return self.failed(Failure.BUDGET,
                                   f"time limit reached while searching the walking lattice ({found.how})")
            if found.stopped and time.perf_counter() >= self.deadline:
                return self.failed(Failure.NO_PATH, f"the walking lattice ran out of its budget ({found.how})")
            if self.prove and not exact and not any(map(disk_reachability(world, start, ignore=self.ignore,
                                                                          cache=self.cache), goals)):
                return self.failed(Failure.PROVEN_NO_PATH,
                                   f"no walking path exists: the disc inscribed in the robot's footprint "
                                   f"(radius {min(world.footprint) / 2.0:g} m) cannot get from the start to "
                                   f"the goal")
            if exact:
                # the complete check only once the exact lattice found nothing either: the usual
                # reason the conservative grid has no path is a stance it shuts in, which the
                # exact lattice walks out of at less than the check's cost
                proven = self._prove_once()
                if proven is not None:
                    return proven
        return None

    def with_planner(self, goals: list[Pose2D], planner: str, step_m: float) -> Outcome[WalkingPath]:
        """OMPL's ``planner`` runs, first on the clearance field alone, then with the world's
        checks, each path certified and pulled taut; the complete check after a few failures."""
        validity, start, budget = self.validity, self.start, self.budget
        resolution = step_m
        goal_list = [g.as_tuple() for g in goals]
        validity.exempt = ((start.x, start.y), *((g.x, g.y) for g in goals))
        for attempt in range(max(1, budget.attempts)):
            remaining = self.deadline - time.perf_counter()
            if remaining <= 0.0 and attempt > 0:
                break
            # the first runs plan on the clearance field alone (strict), later ones ask the world
            validity.strict = attempt < STRICT_ATTEMPTS
            cap = (STRICT_CHECKS if validity.strict
                   else FIRST_ATTEMPT_CHECKS * 2 ** (attempt - STRICT_ATTEMPTS))
            plan = plan_se2(validity, start.as_tuple(), goal_list, self.world.bounds, planner=planner,
                            time_limit_s=max(remaining, 0.0), max_checks=cap,
                            validity_resolution_m=resolution, heading_weight_m=validity.radius,
                            range_m=PLANNER_RANGE,
                            motion_valid=lambda a, b, resolution=resolution: validity.motion_valid(a, b, resolution))
            validity.strict = False
            if plan.exact:
                for path, how in ((plan.path, "planned, shortcut"), (plan.raw_path, "planned")):
                    if validity.path_certified(path):
                        mode = "clearance field" if attempt < STRICT_ATTEMPTS else "collision checks"
                        return self.done(pulled_taut(validity, path),
                                         f"{how}, pulled taut ({plan.planner} on the {mode}, run {attempt + 1})")
                resolution /= 2.0  # it failed validation: plan again, checking motions finer
                continue
            if attempt + 1 >= STRICT_ATTEMPTS + PROVE_AFTER_ATTEMPTS:
                proven = self._prove_once()
                if proven is not None:
                    return proven
        proven = self._prove_once()
        if proven is not None:
            return proven
        proof = self.proof
        why = f"; {proof.detail}" if proof is not None else ""
        if budget.expired():
            return self.failed(Failure.BUDGET, f"time limit reached while planning a walk{why}")
        return self.failed(Failure.NO_PATH, f"the planner found no path within its budget{why}")
