"""The `task-graph` strategy: the paper's environment manipulation task graph (section V).

1. The task graph (`task_graph_model`) is built from the free-space regions, and its
   routes are enumerated in nondecreasing cost under the chosen criterion.
2. If it has no route at all, the complete check of the walking space, with every movable
   object removed, says whether start and goal can be connected at all; if not, the scene
   is unsolvable (``disconnected``, with the proof's statement). A graph with a route
   needs no proof (it costs about 0.35 s on a 10 m x 8 m floor), so it is skipped.
3. Each route is refined object by object (`refine.refine_route`); a route that fails (or
   whose plan fails validation, `PlanningContext.check_plan`) is recorded with its reason
   and the next-best route is tried, until one refines, the routes run out, or the time
   limit passes. A route that fails at an object for want of a stance rules out every
   route with the same beginning (`RouteSearch.reject`). If the routes run out, the
   complete check with every movable removed may still prove the scene ``unsolvable``;
   otherwise the result is ``failed`` (no plan found, none proven impossible).

The deadline reaches every step: the grids stop between heading bins
(`TimeLimitReached`), the samplers through their budgets (`Budget.until`), the refinement
between its steps; the result is then ``timeout`` with a reason saying where it stopped.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass

from envmanip_tamp.plan.model import PlanStatus
from envmanip_tamp.samplers.base import TIME_LIMIT, TimeLimitReached, past
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.samplers.walking_lattice import LATTICE_HEADINGS, LATTICE_RESOLUTION
from envmanip_tamp.samplers.walking_path import GoalRegion, path_exists_proof
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.refine import Refinement, refine_route
from envmanip_tamp.strategies.task_graph_model import Route, TaskGraph, build_task_graph, route_search

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class StrategyResult:
    """What a strategy found: a refinement (``status == "solved"``), or why not
    (``unsolvable`` proven; ``failed``: the strategy gave up without a proof; ``timeout``), with
    the routes it tried and why they failed."""

    status: PlanStatus
    reason: str | None
    refinement: Refinement | None
    attempts: tuple[tuple[tuple[str, ...], str], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", PlanStatus(self.status))  # a status string is taken too


def solve_task_graph(ctx: PlanningContext, cost: str, *, deadline: float) -> StrategyResult:
    """Plan with the task graph under ``cost``; stop at ``deadline`` (``time.perf_counter()``).

    Every step (the proof, the task graph, each sampler call of a refinement) is cut short at
    the deadline, and the result is then ``timeout`` with what was being done.
    """
    if past(deadline):
        return _timeout("before planning", ())
    attempts: list[tuple[tuple[str, ...], str]] = []
    try:
        graph = context_task_graph(ctx, deadline)
        search = route_search(graph, cost, deadline=deadline)
        found = iter(search)
        first = next(found, None)
        if first is None:
            disconnected = _disconnected(ctx, deadline)
            if disconnected is not None:
                return disconnected
        for objects, graph_cost in itertools.chain((first,) if first is not None else (), found):
            route = Route(objects, graph_cost)
            if past(deadline):
                return _timeout(f"after {len(attempts)} route(s)", attempts)
            log.info("refining route %s (graph cost %.3f)", list(route.objects) or "[]", route.cost)
            ruled_out: list[tuple[str, ...]] = []
            with ctx.collision.saved():
                outcome = refine_route(ctx, route.objects, deadline=deadline, ruled_out=ruled_out)
            for prefix in ruled_out:
                log.info("routes beginning [%s] are ruled out", ", ".join(prefix))
                search.reject(prefix)
            if outcome.ok:
                violation = ctx.check_plan(outcome.value) if ctx.check_plan is not None else None
                if violation is None:
                    return StrategyResult("solved", None, outcome.value, tuple(attempts))
                log.warning("route %s refined into a plan that fails validation: %s", list(route.objects),
                            violation)
                attempts.append((route.objects, f"the refined plan fails validation: {violation}"))
                continue
            if past(deadline):
                return _timeout(f"while refining route [{', '.join(route.objects)}] ({outcome.detail})",
                                attempts)
            log.info("route %s failed: %s", list(route.objects), outcome)
            attempts.append((route.objects, str(outcome)))
        if attempts:
            disconnected = _disconnected(ctx, deadline)
            if disconnected is not None:
                return disconnected
    except TimeLimitReached as stop:
        return _timeout(stop.when, attempts)
    if not attempts:
        return StrategyResult("failed", "no route: the task graph has no route from the start to the goal "
                                        "through displaceable objects (and the complete check with every "
                                        "movable object removed does not rule a walk out)", None)
    tried = "; ".join(f"[{', '.join(r) or 'no displacement'}]: {why}" for r, why in attempts[:5])
    more = f"; and {len(attempts) - 5} more" if len(attempts) > 5 else ""
    return StrategyResult("failed", f"every task-graph route failed to refine ({len(attempts)} tried: {tried}{more})",
                          None, tuple(attempts))


def context_task_graph(ctx: PlanningContext, deadline: float | None) -> TaskGraph:
    """The task graph of the context's scene, its regions labelled on the walking lattice's
    grid with every movable in place (one grid for both; `WalkingCache.lattice`)."""
    scene = ctx.scene
    lattice = ctx.cache.lattice(ctx.walking, GridSpec(LATTICE_RESOLUTION, LATTICE_HEADINGS, *scene.bounds),
                                deadline=deadline)
    return build_task_graph(scene, deadline=deadline, grid=lattice.grid(ctx.walking.movable_footprints()),
                            resolution=LATTICE_RESOLUTION, headings=LATTICE_HEADINGS)


def _disconnected(ctx: PlanningContext, deadline: float) -> StrategyResult | None:
    """``unsolvable`` if the complete check proves that even with every movable object
    removed no walk joins start and goal; None if it does not."""
    scene = ctx.scene
    proof = path_exists_proof(ctx.walking, scene.start, GoalRegion.of_goal(scene.goal),
                              ignore=tuple(obj.name for obj in scene.movable), cache=ctx.cache,
                              deadline=deadline)
    if not proof.no_path:
        return None
    return StrategyResult("unsolvable", f"disconnected: even with every movable object removed, {proof.detail}",
                          None)


def _timeout(when: str, attempts) -> StrategyResult:
    return StrategyResult("timeout", f"{TIME_LIMIT} {when}", None, tuple(attempts))
