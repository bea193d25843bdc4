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
from envmanip_tamp.samplers.walk_planner_names import LATTICE, walk_planners
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.registry import strategy as strategy_named
from envmanip_tamp.symbolic.costs import cost_criterion

log = logging.getLogger(__name__)



class InvalidPlanError(EnvmanipError):
    """A strategy produced a plan that fails validation: a bug in the planner."""


def solve(inputs: Inputs, *, strategy: str, cost: str, seed: int, time_limit_s: float,
          progress=None, walk_planner: str = LATTICE, started: float | None = None) -> Plan:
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
    """
    from envmanip_tamp.validation import validate_plan

    if walk_planner not in walk_planners():
        raise EnvmanipError(f"unknown walking planner {walk_planner!r}; known: {', '.join(walk_planners())}")
    started = time.perf_counter() if started is None else started
    deadline = started + time_limit_s
    seed_ompl(seed)
    search = strategy_named(strategy)
    scene = inputs.scene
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

    ctx = PlanningContext.build(scene, seed=seed, domain=inputs.domain, progress=progress, walk_planner=walk_planner,
                                validator=check_plan)
    common["joint_names"] = tuple(ctx.robot.joint_names)
    try:
        result = search(ctx, cost, deadline=deadline)
        elapsed = time.perf_counter() - started
        if result.status != "solved":
            return Plan(status=result.status, reason=result.reason,
                        metrics=Metrics(planning_time_s=elapsed, sampler_calls=ctx.stats.calls(),
                                        sampler_successes={n: c.successes
                                                           for n, c in ctx.stats.counters.items()}),
                        **common)
        r = result.refinement
        plan = Plan(status="solved", displaced=r.displaced, steps=r.steps,
                    metrics=Metrics(cost=cost_criterion(cost).plan_cost({"walk-distance": r.walk_distance, "workload": r.workload,
                                                                           "displacements": len(r.displaced)}),
                                    walk_distance=r.walk_distance, workload=r.workload,
                                    planning_time_s=elapsed, sampler_calls=ctx.stats.calls(),
                                    sampler_successes={n: c.successes
                                                       for n, c in ctx.stats.counters.items()}),
                    **common)
        # the final gate: a refinement the strategy had validated (the same object) passed it
        violation = None if any(r is result.refinement for r in passed) else validate_plan(plan, scene,
                                                                                             robot=ctx.robot)
    finally:
        ctx.close()
    if violation is not None:
        raise InvalidPlanError(f"the {strategy} strategy made a plan that fails validation: {violation}")
    return _with_walk_efficiency(plan, scene, deadline + WALK_BOUND_GRACE * time_limit_s + 0.2)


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
