"""The cost criteria (``--cost``): which metric fluents a plan minimises, in which order.

Per the header of ``domains/envmanip.pddl``:

- ``distance``: walk-distance (m)
- ``workload``: workload (kg), then walk-distance to break ties
- ``objects``: displacements (count), then walk-distance to break ties
- ``time``: execution-time (s; the domain's estimate while planning), then walk-distance

A criterion maps a :class:`~envmanip_tamp.symbolic.successors.GroundAction` to the tuple of
its increments of those fluents, the cost vector the searches add and compare
lexicographically. Look one up with :func:`cost_criterion`; add one to :data:`COSTS`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from envmanip_tamp.errors import EnvmanipError
from envmanip_tamp.symbolic.successors import GroundAction

__all__ = ["COSTS", "CostCriterion", "UnknownCostError", "cost_criterion"]


class UnknownCostError(EnvmanipError, ValueError):
    """A cost criterion name that is not in :data:`COSTS`."""


@dataclass(frozen=True, slots=True)
class CostCriterion:
    """Minimise the metric ``fluents`` lexicographically, the first one first."""

    name: str
    fluents: tuple[str, ...]
    description: str

    def __call__(self, action: GroundAction) -> tuple[float, ...]:
        increments = action.increments
        return tuple(increments.get(f, 0.0) for f in self.fluents)

    @property
    def zero(self) -> tuple[float, ...]:
        return (0.0,) * len(self.fluents)

    def plan_cost(self, totals: Mapping[str, float]) -> float:
        """A plan's ``metrics.cost``: its total of the first fluent (``totals``: fluent name ->
        the plan's total, e.g. ``{"walk-distance": 11.8, "workload": 10.0, "displacements": 3}``)."""
        return float(totals[self.fluents[0]])


COSTS: Mapping[str, CostCriterion] = MappingProxyType({
    c.name: c for c in (
        CostCriterion("distance", ("walk-distance",), "walking distance (m)"),
        CostCriterion("workload", ("workload", "walk-distance"),
                      "workload (kg, mass x manipulation factor), then walking distance"),
        CostCriterion("objects", ("displacements", "walk-distance"),
                      "number of displaced objects, then walking distance"),
        CostCriterion("time", ("execution-time", "walk-distance"),
                      "execution time (s; the plan's walking patterns and motions), then walking distance"),
    )
})


def cost_criterion(name: str) -> CostCriterion:
    """The criterion called ``name``; :class:`UnknownCostError` lists the known ones."""
    try:
        return COSTS[name]
    except KeyError:
        raise UnknownCostError(f"unknown cost criterion {name!r}; known: "
                               f"[{', '.join(sorted(COSTS))}]") from None
