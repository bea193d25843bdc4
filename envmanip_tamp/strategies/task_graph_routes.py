"""The routes of the environment manipulation task graph, in cost order, without stalling.

A route is a simple path ``start`` -> ``goal`` of the task graph; its inner nodes are the
objects to displace, in order. `RouteSearch` enumerates them in nondecreasing cost by a
best-first search over *partial* routes: a partial route ``start, n1, ..., nk`` is ranked by
its cost plus the cheapest cost from ``nk`` to ``goal`` in the whole graph (a Dijkstra on the
reversed graph, once: a lower bound, consistent), so complete routes come out cheapest first.

Routes that could skip some of their objects are never built (``chordless``): a node may be
appended only if no earlier node of the partial route, other than the last, has an arc to it
(that arc would be a chord: the objects between could stay where they are). Simplicity and
this rule are checked as each partial route grows, not by filtering finished routes, so the
next route comes after a number of steps bounded by the partial routes it has to look at,
not by the number of routes with chords (on a 300-object graph where every object of a room
joins every other, those are astronomically many).

`RouteSearch.reject` rules out every route that begins with a given sequence of objects (the
strategy calls it when refining a route failed at an object for a reason that only its
prefix decides, such as "no standing location"); such routes are skipped, and so are their
partial routes, which are never grown.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Iterator
from typing import TYPE_CHECKING

from envmanip_tamp.samplers.base import stop_if_past

if TYPE_CHECKING:  # networkx (0.13 s to import) is loaded when a graph is first made
    import networkx as nx

START, GOAL = "start", "goal"
CLOCK_EVERY = 512
"""Partial routes looked at between two looks at the clock."""


class RouteSearch:
    """Routes of ``graph`` from `START` to `GOAL` in nondecreasing ``weight`` (an edge attribute).

    Iterating yields ``(objects, cost)`` pairs. ``deadline`` (a ``time.perf_counter()`` value)
    is checked while searching (`envmanip_tamp.samplers.base.TimeLimitReached`)."""

    def __init__(self, graph: nx.DiGraph, weight: str, *, chordless: bool = True,
                 deadline: float | None = None) -> None:
        self.graph = graph
        self.weight = weight
        self.chordless = chordless
        self.deadline = deadline
        self.rejected: set[tuple[str, ...]] = set()
        self.looked_at = 0
        """Partial routes popped so far (a measure of the search's work)."""
        if START in graph and GOAL in graph:
            import networkx as nx

            self._to_goal = nx.single_source_dijkstra_path_length(graph.reverse(copy=False), GOAL, weight=weight)
        else:
            self._to_goal = {}

    def reject(self, prefix: tuple[str, ...]) -> None:
        """Skip every route whose objects begin with ``prefix``."""
        self.rejected.add(tuple(prefix))

    def _ruled_out(self, objects: tuple[str, ...]) -> bool:
        return any(objects[:k] in self.rejected for k in range(1, len(objects) + 1))

    def __iter__(self) -> Iterator[tuple[tuple[str, ...], float]]:
        if START not in self._to_goal:
            return
        graph, weight = self.graph, self.weight
        counter = itertools.count()
        # (f, tie, cost so far, path, nodes on it, nodes the earlier ones reach)
        heap = [(self._to_goal[START], next(counter), 0.0, (START,), frozenset((START,)), frozenset())]
        while heap:
            _, _, cost, path, members, reached = heapq.heappop(heap)
            self.looked_at += 1
            if self.looked_at % CLOCK_EVERY == 0:
                stop_if_past(self.deadline, "enumerating the task graph's routes")
            last = path[-1]
            objects = path[1:-1] if last == GOAL else path[1:]
            if self._ruled_out(objects):
                continue
            if last == GOAL:
                yield objects, cost
                continue
            # after ``last`` joins the earlier nodes, what they reach may not come next but one
            reach_next = reached | frozenset(graph.successors(last)) if self.chordless else reached
            for nxt, data in graph[last].items():
                if nxt in members or nxt not in self._to_goal:
                    continue
                if self.chordless and nxt in reached:
                    continue  # an earlier node has an arc to it: a chord
                g = cost + data[weight]
                heapq.heappush(heap, (g + self._to_goal[nxt], next(counter), g, path + (nxt,),
                                      members | {nxt}, reach_next))
