"""Cost-optimal symbolic search with lexicographic cost vectors, and plan enumeration.

Both searches are functions over a small protocol (:class:`SearchTask`): ``initial_state``,
``goal_reached(state)``, ``successors(state) -> [(action, state)]`` and ``key(state)`` (the
hashable identity duplicate detection compares). :class:`~envmanip_tamp.symbolic.successors.Task`
implements it for a :class:`~envmanip_tamp.symbolic.problem.Problem`; ``plan_search`` and
``iter_plans`` accept either.

Costs. ``cost(action)`` is a tuple of non-negative numbers, e.g. ``(workload, walk-distance)``
(see :mod:`envmanip_tamp.symbolic.costs`). Path costs add component-wise and compare
lexicographically (Python tuple order). The empty plan costs ``()``, shorter vectors being
zero-padded when added. A ``heuristic(state)`` returns such a tuple too; it must be
*consistent* in that order (``h(s) <= cost(a) + h(s')`` lexicographically; the zero heuristic
is) for the first plan found to be optimal. Nodes are reopened when reached more cheaply, so an
inconsistent but admissible heuristic still gives optimal plans, at more expansions.

``plan_search`` is A* (uniform-cost search without a heuristic) with duplicate detection on
``key(state)``: time O(E log V) for the V states and E transitions it reaches below the
optimal cost, memory O(V).

``iter_plans`` enumerates distinct plans in nondecreasing cost by Lawler's partition (the
generalisation of Yen's k-shortest-paths algorithm): a subproblem is "plans that start with the
prefix P and whose next action is not in F"; its best plan is P + an A* search from the state
after P that never revisits a state of P and skips the actions in F as first steps. When a
subproblem's plan P + a1..am is reported, it splits into m subproblems (P + a1..a(i-1), {ai}),
the first one keeping F. Plans are loopless (no state repeats) and end at the first goal state
they reach; plans that differ only in an action's arguments (two trajectories between the same
states) are distinct. Cost: up to m A* searches per reported plan of length m, each over the
states not on the prefix; successors are memoised per state by ``Task``, so repeated searches
only pay for the queue operations. With tens of objects and a few hundred facts a search
expands well under 10^4 states.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Hashable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol

from envmanip_tamp.symbolic.problem import Problem
from envmanip_tamp.symbolic.successors import GroundAction, Task, plan_text

__all__ = ["DEFAULT_MAX_EXPANSIONS", "CostVector", "SearchResult", "SearchTask", "iter_plans",
           "plan_search"]

DEFAULT_MAX_EXPANSIONS = 200_000
CostVector = tuple[float, ...]
Status = Literal["solved", "unreachable", "limit"]


class SearchTask(Protocol):
    """What the searches need of a task."""

    @property
    def initial_state(self) -> Any: ...

    def goal_reached(self, state: Any) -> bool: ...

    def successors(self, state: Any) -> Iterable[tuple[Any, Any]]: ...

    def key(self, state: Any) -> Hashable: ...


@dataclass(frozen=True, slots=True)
class SearchResult:
    """The outcome of a search.

    ``status`` is ``"solved"`` (``plan`` holds the actions, ``cost`` its cost vector),
    ``"unreachable"`` (the search space was exhausted: no plan exists) or ``"limit"`` (the
    expansion budget ran out first); ``reason`` says it in words. ``expanded`` counts state
    expansions (cumulative over an enumeration for :func:`iter_plans`).
    """

    plan: tuple[GroundAction, ...] | None
    cost: CostVector
    expanded: int
    status: Status
    reason: str

    @property
    def solved(self) -> bool:
        return self.plan is not None

    def text(self) -> str:
        """The plan as PDDL text, one action a line (empty if unsolved)."""
        return plan_text(self.plan or ())


def _add(a: Sequence[float], b: Sequence[float]) -> CostVector:
    if len(a) == len(b):
        return tuple(x + y for x, y in zip(a, b))
    n = max(len(a), len(b))
    return tuple(x + y for x, y in zip((*a, *[0.0] * (n - len(a))), (*b, *[0.0] * (n - len(b)))))


def _as_task(problem: Problem | SearchTask) -> SearchTask:
    return Task(problem) if isinstance(problem, Problem) else problem


@dataclass(frozen=True, slots=True)
class _Found:
    steps: tuple[tuple[Any, Any], ...]  # (action, state after it)
    cost: CostVector


def _astar(task: SearchTask, cost: Callable[[Any], CostVector], heuristic, start: Any,
           g0: CostVector, banned: frozenset, banned_first: frozenset, budget: int
           ) -> tuple[_Found | None, int, Status]:
    """Best path from ``start`` (reached at cost ``g0``) to a goal, avoiding ``banned`` states
    and, as first step, the actions in ``banned_first``."""
    h = heuristic or (lambda state: ())
    counter = itertools.count()
    start_key = task.key(start)
    best = {start_key: g0}
    parent: dict[Hashable, tuple[Hashable, Any, Any] | None] = {start_key: None}
    heap = [(_add(g0, h(start)), next(counter), g0, start_key, start)]
    expanded = 0
    while heap:
        _, _, g, key, state = heapq.heappop(heap)
        if g > best[key]:
            continue  # a stale entry: reached more cheaply since
        if task.goal_reached(state):
            steps = []
            while (link := parent[key]) is not None:
                key, action, after = link[0], link[1], link[2]
                steps.append((action, after))
            return _Found(tuple(reversed(steps)), g), expanded, "solved"
        if expanded >= budget:
            return None, expanded, "limit"
        expanded += 1
        for action, nxt in task.successors(state):
            if key == start_key and action in banned_first:
                continue
            c = cost(action)
            if any(x < 0 for x in c):
                raise ValueError(f"cost {c} of {action} has a negative component")
            nkey = task.key(nxt)
            if nkey in banned:
                continue
            g2 = _add(g, c)
            old = best.get(nkey)
            if old is None or g2 < old:
                best[nkey] = g2
                parent[nkey] = (key, action, nxt)
                heapq.heappush(heap, (_add(g2, h(nxt)), next(counter), g2, nkey, nxt))
    return None, expanded, "unreachable"


def plan_search(problem: Problem | SearchTask, cost: Callable[[Any], CostVector], *,
                heuristic: Callable[[Any], CostVector] | None = None,
                max_expansions: int = DEFAULT_MAX_EXPANSIONS) -> SearchResult:
    """A cheapest plan of ``problem`` (a :class:`Problem` or any :class:`SearchTask`).

    ``max_expansions`` bounds the number of states expanded.
    """
    task = _as_task(problem)
    found, expanded, status = _astar(task, cost, heuristic, task.initial_state, (),
                                     frozenset(), frozenset(), max_expansions)
    if found is None:
        return SearchResult(None, (), expanded, status, _reason(status, expanded))
    plan = tuple(a for a, _ in found.steps)
    return SearchResult(plan, found.cost, expanded, "solved",
                        f"found a plan of {len(plan)} action(s) after {expanded} expansion(s)")


def _reason(status: Status, expanded: int) -> str:
    if status == "limit":
        return f"expansion limit reached after {expanded} expansion(s)"
    return f"goal unreachable: search space exhausted after {expanded} expansion(s)"


def iter_plans(problem: Problem | SearchTask, cost: Callable[[Any], CostVector], *,
               heuristic: Callable[[Any], CostVector] | None = None,
               max_expansions: int = DEFAULT_MAX_EXPANSIONS
               ) -> Iterator[SearchResult]:
    """Distinct loopless plans in nondecreasing cost (Lawler's partition; see the module doc).

    Yields solved results only; ``expanded`` is cumulative. ``max_expansions`` bounds all
    searches together. When the enumeration stops, the generator's return value (the
    ``StopIteration.value``) is an unsolved result saying why: no further plan
    (``"unreachable"``) or the budget (``"limit"``).
    """
    task = _as_task(problem)
    init = task.initial_state
    used = 0
    counter = itertools.count()
    queue: list = []

    def solve(prefix: tuple[tuple[Any, Any], ...], g0: CostVector, forbidden: frozenset
              ) -> Status:
        nonlocal used
        start = prefix[-1][1] if prefix else init
        banned = frozenset([task.key(init), *(task.key(s) for _, s in prefix)])
        found, expanded, status = _astar(task, cost, heuristic, start, g0, banned, forbidden,
                                         max_expansions - used)
        used += expanded
        if found is not None:
            heapq.heappush(queue, (found.cost, next(counter), prefix + found.steps,
                                   len(prefix), forbidden))
        return status

    if solve((), (), frozenset()) == "limit":
        return SearchResult(None, (), used, "limit", _reason("limit", used))
    while queue:
        total, _, steps, deviation, forbidden = heapq.heappop(queue)
        plan = tuple(a for a, _ in steps)
        yield SearchResult(plan, total, used, "solved",
                           f"plan {len(plan)} action(s) long, {used} expansion(s) so far")
        g = ()
        for i, (action, _) in enumerate(steps):
            if i >= deviation:
                banned_first = (forbidden if i == deviation else frozenset()) | {action}
                if solve(steps[:i], g, banned_first) == "limit":
                    return SearchResult(None, (), used, "limit", _reason("limit", used))
            g = _add(g, cost(action))
    return SearchResult(None, (), used, "unreachable",
                        f"no further plan: search space exhausted after {used} expansion(s)")
