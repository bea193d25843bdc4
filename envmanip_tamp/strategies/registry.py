"""The registry of search strategies, which feeds ``envmanip solve --strategy``.

``task-graph`` is the paper's environment manipulation task graph (`task_graph`);
``backtrack`` the generic task-and-motion search over the domain's actions (`backtrack`).

Each entry names its implementation as a ``module:function`` string, imported on first use
(as `envmanip_tamp.samplers.registry` does for samplers): listing the strategies, for the
command line's choices and help, loads none of the geometric backends.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from envmanip_tamp.strategies.task_graph import StrategyResult

Strategy = Callable[..., "StrategyResult"]
"""``strategy(ctx, cost, *, deadline) -> StrategyResult``."""

STRATEGIES: Mapping[str, str] = MappingProxyType({
    "task-graph": "envmanip_tamp.strategies.task_graph:solve_task_graph",
    "backtrack": "envmanip_tamp.strategies.backtrack:solve_backtrack",
})
"""Strategy name -> its implementation, ``module:function`` (`strategy` imports it)."""


def strategy(name: str) -> Strategy:
    """The strategy ``name``, imported now; an unknown name raises listing the known ones."""
    try:
        target = STRATEGIES[name]
    except KeyError:
        raise KeyError(f"unknown strategy {name!r}; known: {', '.join(STRATEGIES)}") from None
    module, function = target.split(":")
    return getattr(importlib.import_module(module), function)


__all__ = ["STRATEGIES", "Strategy", "strategy"]
