"""The registry of search strategies, which feeds ``envmanip solve --strategy``.

``task-graph`` is the paper's environment manipulation task graph (`task_graph`);
``backtrack`` the generic task-and-motion search over the domain's actions (`backtrack`).
"""

from __future__ import annotations

from collections.abc import Callable
from types import MappingProxyType

from envmanip_tamp.strategies.backtrack import solve_backtrack
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.task_graph import StrategyResult, solve_task_graph

Strategy = Callable[..., StrategyResult]
"""``strategy(ctx, cost, *, deadline) -> StrategyResult``."""

STRATEGIES: MappingProxyType[str, Strategy] = MappingProxyType({
    "task-graph": solve_task_graph,
    "backtrack": solve_backtrack,
})


def strategy(name: str) -> Strategy:
    """The strategy ``name``; an unknown name raises listing the known ones."""
    try:
        return STRATEGIES[name]
    except KeyError:
        raise KeyError(f"unknown strategy {name!r}; known: {', '.join(STRATEGIES)}") from None


__all__ = ["STRATEGIES", "PlanningContext", "StrategyResult", "strategy"]
