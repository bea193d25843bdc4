"""The registry of search strategies, which feeds ``envmanip solve --strategy``.

Only strategies that work are listed: the generic `backtrack` search over the domain's
actions is not implemented yet, so it is absent rather than faked.
"""

from __future__ import annotations

from collections.abc import Callable
from types import MappingProxyType

from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.task_graph import StrategyResult, solve_task_graph

Strategy = Callable[..., StrategyResult]
"""``strategy(ctx, cost, *, deadline) -> StrategyResult``."""

STRATEGIES: MappingProxyType[str, Strategy] = MappingProxyType({
    "task-graph": solve_task_graph,
})


def strategy(name: str) -> Strategy:
    """The strategy ``name``; an unknown name raises listing the known ones."""
    try:
        return STRATEGIES[name]
    except KeyError:
        raise KeyError(f"unknown strategy {name!r}; known: {', '.join(STRATEGIES)}") from None


__all__ = ["STRATEGIES", "PlanningContext", "StrategyResult", "strategy"]
