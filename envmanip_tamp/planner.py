"""Solving a problem end to end: build the world, run a strategy, validate, make the plan.

This is what ``envmanip solve`` calls. Every plan reported ``solved`` has passed the same
checks as ``envmanip validate``; a plan that fails them is a bug, reported as such, never
an output. A solved plan's metrics then get its walk efficiency (`envmanip_tamp.plan.walk_bound`:
the distance walked over the summed lower bounds of its walks), measured after planning.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

from envmanip_tamp.backends.ompl_planning import seed_ompl
from envmanip_tamp.errors import EnvmanipError
from envmanip_tamp.inputs import Inputs
from envmanip_tamp.plan.model import Metrics, Plan
from envmanip_tamp.plan.walk_bound import walk_efficiency
from envmanip_tamp.samplers.base import TIME_LIMIT, Failure
from envmanip_tamp.samplers.memory_budget import cache_bounds, check_memory
from envmanip_tamp.samplers.walk_planner_names import LATTICE, walk_planners
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.registry import strategy as strategy_named
from envmanip_tamp.strategies.walking_modes import NONE, PATTERN, WALKING_MODES, planning_scene
from envmanip_tamp.symbolic.costs import cost_criterion

log = logging.getLogger(__name__)

PATTERN_SHARE = 0.5
"""The share of the time limit a search with walking patterns (``--walking pattern``) has before
the planner searches for base paths instead (`solve`)."""


class InvalidPlanError(EnvmanipError):
    """A strategy produced a plan that fails validation: a bug in the planner."""


def solve(inputs: Inputs, *, strategy: str, cost: str, seed: int, time_limit_s: float,
          progress=None, walk_planner: str = LATTICE, started: float | None = None,
          walking: str | None = None, memory_limit_gb: float | None = None) -> Plan:
    """Plan for ``inputs``.

    The plan's status is ``solved``; ``unsolvable`` (proved: the reason states the proof);
    ``failed`` (the strategy gave up without a proof; the reason says what it tried); or
    ``timeout``. A solved plan's metrics hold its walk efficiency, computed after
    validation (not counted in ``planning_time_s``) and cut short, left unrecorded, at
    `WALK_BOUND_GRACE` past the deadline.

    Args:
        strategy: a name in `envmanip_tamp.strategies.registry.STRATEGIES`.
        cost: a name in `envmanip_tamp.symbolic.costs.COSTS`.
        seed: seeds the run's random generator and OMPL (once per process).
        time_limit_s: wall-clock seconds for planning (building the world included).
        walk_planner: a name of `envmanip_tamp.samplers.walking_path.walk_planners`.
        started: the ``time.perf_counter()`` value at which the run began (the command line
            passes its own start, so that reading the inputs counts too); default: now. The
            deadline is ``started + time_limit_s``.
        walking: ``pattern`` (footsteps, walking patterns and walking motions on every walk,
            `envmanip_tamp.strategies.walking_patterns`), ``none`` (base paths only), or
            None: ``none``, but ``pattern`` for ``cost`` ``time`` (which needs them).
        memory_limit_gb: the bound (GB, 2^30 bytes) on planning memory, estimated from the
            floor before anything is built (`envmanip_tamp.samplers.memory_budget`): a floor
            whose estimate exceeds it raises `MemoryLimitError` (exit 2); None: no bound.
    """
    from envmanip_tamp.validation import ValidationTimeout, validate_plan
    from envmanip_tamp.validation.base import WALKING_CHECKS

    if walk_planner not in walk_planners():
        raise EnvmanipError(f"unknown walking planner {walk_planner!r}; known: {', '.join(walk_planners())}")
    walking = walking_mode(inputs, walking, cost)
    budget = None if memory_limit_gb is None else check_memory(inputs.scene, memory_limit_gb)
    started = time.perf_counter() if started is None else started
    deadline = started + time_limit_s
    seed_ompl(seed)
    search = strategy_named(strategy)
    scene = inputs.scene
    planning = planning_scene(scene, walking)  # with walking patterns: room for the legs to step
    common = {"scene": scene.name, "domain": inputs.domain.name, "strategy": strategy, "cost": cost, "seed": seed}
    passed: list[object] = []

    def check_plan(refinement, robot) -> object | None:
        """The first violation of the plan a refinement makes, or None (remembered)."""
        candidate = Plan(status="solved", displaced=refinement.displaced, steps=refinement.steps,
                         metrics=Metrics(), **{**common, "joint_names": tuple(robot.joint_names)})
        violation = validate_plan(candidate, scene, robot=robot)
        if violation is None:
            passed.append(refinement)
        return violation

    def context(planning_in, mode: str) -> PlanningContext:
        built = PlanningContext.build(planning_in, seed=seed, domain=inputs.domain, progress=progress,
                                      walk_planner=walk_planner, validator=check_plan, walking_mode=mode)
        if budget is not None:  # what the cache keeps across walks: no more than the estimate leaves room for
            built.cache.max_field_bytes, built.cache.max_grid_bytes = cache_bounds(memory_limit_gb, budget)
        return built

    if time.perf_counter() >= deadline:  # the limit spent reading the inputs: build no world
        return Plan(status="timeout", reason=f"{TIME_LIMIT} before planning",
                    metrics=Metrics(planning_time_s=time.perf_counter() - started), **common)
    ctx = context(planning, walking)
    common["joint_names"] = tuple(ctx.robot.joint_names)
    # with walking patterns the search needs room to walk (the stepping footprint, the sway,
    # the walking motions): where it finds no plan in its share of the time, that says
    # nothing of the base paths, which are searched for in the rest, as with --walking none
    share = deadline if walking != PATTERN else started + PATTERN_SHARE * time_limit_s
    result = search(ctx, cost, deadline=share)
    if walking == PATTERN and result.status != "solved" and time.perf_counter() < deadline:
        log.warning("no plan leaves the robot room to walk on footsteps (%s); searching for base paths",
                    result.reason)
        ctx = context(scene, NONE)
        result = search(ctx, cost, deadline=deadline)
    elapsed = time.perf_counter() - started

    def counts() -> dict:
        return {"sampler_calls": ctx.stats.calls(),
                "sampler_successes": {n: c.successes for n, c in ctx.stats.counters.items()}}

    def unsolved(status: str, reason: str, seconds: float) -> Plan:
        return Plan(status=status, reason=reason, metrics=Metrics(planning_time_s=seconds, **counts()), **common)

    if result.status != "solved":
        return unsolved(result.status, result.reason, elapsed)
    r = result.refinement
    totals = {"walk-distance": r.walk_distance, "workload": r.workload, "displacements": len(r.displaced)}

    def make(walked=None) -> Plan:
        """The solved plan: base paths only, or with the walking patterns of ``walked`` (its
        planning time is set once it is validated)."""
        if walked is None:
            steps, summary, extra = r.steps, None, {}
        else:
            steps, summary = walked.steps, walked.summary
            extra = {"footsteps": walked.footsteps, "execution_time_s": walked.execution_time_s}
        values = {**totals, "execution-time": extra.get("execution_time_s", 0.0)}
        return Plan(status="solved", displaced=r.displaced, steps=steps, walking=summary,
                    metrics=Metrics(cost=cost_criterion(cost).plan_cost(values), walk_distance=r.walk_distance,
                                    workload=r.workload, **counts(), **extra),  # planning time: below
                    **common)

    base = None if cost == "time" else make()
    plan, why_not = base, None
    if walking == PATTERN:
        from envmanip_tamp.strategies.walking_patterns import add_walking_patterns  # the walking library

        walked = add_walking_patterns(ctx, r.steps, deadline)
        if walked.ok:
            plan = make(walked.value)
        elif walked.failure is Failure.BUDGET:
            return unsolved("timeout", f"the time limit ran out making the walking patterns: {walked.detail}",
                            time.perf_counter() - started)
        else:
            why_not = walked.detail
    violation = None
    if plan is not None and plan.walking is not None:
        try:  # by the run's deadline: the base paths (validated by the search) need no more
            violation = validate_plan(plan, scene, robot=ctx.robot, deadline=deadline)
        except ValidationTimeout:
            why_not, plan = "the time limit ran out validating its walking patterns", base
            if plan is None:
                return unsolved("timeout", f"{TIME_LIMIT} validating the walking patterns",
                                time.perf_counter() - started)
        if violation is not None and violation.check in WALKING_CHECKS:
            why_not, plan, violation = f"its walking patterns fail validation: {violation}", base, None
    if plan is None:
        return unsolved("failed", f"--cost time needs walking patterns, and the plan found has none: {why_not}",
                        time.perf_counter() - started)
    if why_not is not None:  # the plan stands on its base paths; its walks have no walking motion
        log.warning("no walking patterns, the plan has base paths only: %s", why_not)
    if plan.walking is None:
        # the final gate: a refinement the strategy had validated (the same object) passed it
        validated = any(p is result.refinement for p in passed)
        violation = None if validated else validate_plan(plan, scene, robot=ctx.robot)
    if violation is not None:
        raise InvalidPlanError(f"the {strategy} strategy made a plan that fails validation: {violation}")
    # the planning time of a solved plan counts its validation (with walking patterns, seconds)
    plan = replace(plan, metrics=replace(plan.metrics, planning_time_s=time.perf_counter() - started))
    return _with_walk_efficiency(plan, scene, deadline + WALK_BOUND_GRACE * time_limit_s + 0.2)


def walking_mode(inputs: Inputs, walking: str | None, cost: str) -> str:
    """The run's ``--walking`` (`envmanip_tamp.strategies.walking_modes.WALKING_MODES`):
    ``walking`` if given, else ``none`` (``pattern`` for the ``time`` cost). Raises
    `EnvmanipError` for a mode the robot or ``cost`` cannot have."""
    robot = inputs.scene.robot
    if walking is None:
        walking = PATTERN if cost == "time" and robot.walking is not None else NONE
    if walking not in WALKING_MODES:
        raise EnvmanipError(f"unknown walking mode {walking!r}; known: {', '.join(WALKING_MODES)}")
    if walking == PATTERN and robot.walking is None:
        raise EnvmanipError(f"--walking pattern: robot {robot.name!r} has no 'walking' section in its "
                            "description (expected walking parameters, or --walking none)")
    if cost == "time" and walking != PATTERN:
        raise EnvmanipError("--cost time needs walking patterns (expected --walking pattern)")
    return walking


WALK_BOUND_GRACE = 0.025
"""The walk bounds may run this fraction of the time limit (plus 0.2 s) past the deadline:
half of what the contract allows a run beyond its limit."""


def _with_walk_efficiency(plan: Plan, scene, deadline: float) -> Plan:
    """``plan`` with ``walk_bound``, ``walk_efficiency`` and ``walk_efficiency_max`` in its
    metrics (unchanged if the bounds do not finish by ``deadline``)."""
    try:
        walks = walk_efficiency(plan, scene, deadline=deadline)
    except TimeoutError as stop:
        log.warning("walk efficiency not recorded: %s", stop)
        return plan
    log.info("walk bounds: %.2f m for %.2f m walked in %d walks (%.3f s)", walks.bound_m, walks.walked_m,
             len(walks.walks), walks.time_s)
    metrics = replace(plan.metrics, walk_bound=walks.bound_m, walk_efficiency=walks.efficiency,
                      walk_efficiency_max=walks.worst)
    return replace(plan, metrics=metrics)
