"""The `task-graph` strategy: the paper's environment manipulation task graph (section V).

1. With every movable object removed, the complete check of the walking space decides at
   once whether start and goal can be connected at all; if not, the scene is unsolvable.
2. The task graph (`task_graph_model`) is built from the free-space regions, and its
   routes are enumerated in nondecreasing cost under the chosen criterion.
3. Each route is refined object by object (`refine.refine_route`); a route that fails is
   recorded with its reason and the next-best route is tried, until one refines, the
   routes run out (no plan), or the time limit passes.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

from envmanip_tamp.samplers.walking_path import GoalRegion, path_exists_proof
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.refine import Refinement, refine_route
from envmanip_tamp.strategies.task_graph_model import build_task_graph, routes

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class StrategyResult:
    """What a strategy found: a refinement (``status == "solved"``), or why not
    (``unsolvable`` proven, or ``timeout``), with the routes it tried and why they failed."""

    status: str
    reason: str | None
    refinement: Refinement | None
    attempts: tuple[tuple[tuple[str, ...], str], ...] = ()


def solve_task_graph(ctx: PlanningContext, cost: str, *, deadline: float) -> StrategyResult:
    """Plan with the task graph under ``cost``; stop at ``deadline`` (``time.perf_counter()``)."""
    scene = ctx.scene
    everything = tuple(obj.name for obj in scene.movable)
    proof = path_exists_proof(ctx.walking, scene.start, GoalRegion.of_goal(scene.goal), ignore=everything,
                              cache=ctx.cache)
    if proof.no_path:
        return StrategyResult("unsolvable", f"disconnected: even with every movable object removed, {proof.detail}",
                              None)
    graph = build_task_graph(scene)
    attempts: list[tuple[tuple[str, ...], str]] = []
    for route in routes(graph, cost):
        if time.perf_counter() > deadline:
            return StrategyResult("timeout", f"time limit reached after {len(attempts)} route(s)", None,
                                  tuple(attempts))
        log.info("refining route %s (graph cost %.3f)", list(route.objects) or "[]", route.cost)
        with ctx.collision.saved():
            outcome = refine_route(ctx, route.objects)
        if outcome.ok:
            return StrategyResult("solved", None, outcome.value, tuple(attempts))
        log.info("route %s failed: %s", list(route.objects), outcome)
        attempts.append((route.objects, str(outcome)))
    if not attempts:
        return StrategyResult("unsolvable", "no route: the task graph has no route from the start to the goal "
                                            "through displaceable objects", None)
    tried = "; ".join(f"[{', '.join(r) or 'no displacement'}]: {why}" for r, why in attempts[:5])
    return StrategyResult("unsolvable", f"no route: every task-graph route failed to refine ({tried})", None,
                          tuple(attempts))
