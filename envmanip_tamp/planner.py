"""Solving a problem end to end: build the world, run a strategy, validate, make the plan.

This is what ``envmanip solve`` calls. Every plan reported ``solved`` has passed the same
checks as ``envmanip validate``; a plan that fails them is a bug, reported as such, never
an output.
"""

from __future__ import annotations

import logging
import time

from envmanip_tamp.backends.ompl_planning import seed_ompl
from envmanip_tamp.errors import EnvmanipError
from envmanip_tamp.plan.model import Metrics, Plan
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.registry import strategy as strategy_named
from envmanip_tamp.world.inputs import Inputs

log = logging.getLogger(__name__)

COST_VALUES = {
    "distance": lambda walk, workload, count: walk,
    "workload": lambda walk, workload, count: workload,
    "objects": lambda walk, workload, count: float(count),
}
"""The plan's ``metrics.cost`` under each criterion (the first of its lexicographic terms)."""


class InvalidPlanError(EnvmanipError):
    """A strategy produced a plan that fails validation: a bug in the planner."""


def solve(inputs: Inputs, *, strategy: str, cost: str, seed: int, time_limit_s: float,
          progress=None) -> Plan:
    """Plan for ``inputs``; the plan's status is ``solved``, ``unsolvable`` or ``timeout``.

    Args:
        strategy: a name in `envmanip_tamp.strategies.registry.STRATEGIES`.
        cost: a name in ``COST_VALUES``.
        seed: seeds the run's random generator and OMPL (once per process).
        time_limit_s: wall-clock seconds for planning (building the world included).
    """
    from envmanip_tamp.plan.validate import validate_plan

    started = time.perf_counter()
    deadline = started + time_limit_s
    seed_ompl(seed)
    search = strategy_named(strategy)
    scene = inputs.scene
    ctx = PlanningContext.build(scene, seed=seed, domain=inputs.domain, progress=progress)
    common = dict(scene=scene.name, domain=inputs.domain.name, strategy=strategy, cost=cost, seed=seed,
                  joint_names=tuple(ctx.robot.joint_names))
    passed: list[object] = []

    def check_plan(refinement) -> object | None:
        """The first violation of the plan a refinement makes, or None (remembered)."""
        candidate = Plan(status="solved", displaced=refinement.displaced, steps=refinement.steps,
                         metrics=Metrics(), **common)
        violation = validate_plan(candidate, scene, robot=ctx.robot)
        if violation is None:
            passed.append(refinement)
        return violation

    ctx.check_plan = check_plan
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
                    metrics=Metrics(cost=COST_VALUES[cost](r.walk_distance, r.workload, len(r.displaced)),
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
    return plan
