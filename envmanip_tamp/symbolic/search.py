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

Heuristics (:data:`~envmanip_tamp.symbolic.relaxed.HEURISTICS`). The default, ``"hmax"``, is
h_max of the delete relaxation: admissible and consistent, so plans stay optimal, and it
prunes states from which even the relaxation cannot reach the goal. ``"ff"`` and ``"hadd"``
are better informed but inadmissible; ``"blind"`` (or ``None``) is uniform-cost search.
Blind search is exponential in the number of objects the robot *could* move on the way
(every subset of them is a state below the optimal cost); h_max removes most of them, but the
relaxation does not see that the robot must walk back after a displacement, so with tens of
movable objects near the route the optimal search can still expand 10^3-10^4 states (about
0.4 ms each). ``weight`` > 1 (weighted A*) then finds a plan within ``weight`` times the
optimal cost in a few hundred expansions.

``iter_plans`` enumerates distinct plans in nondecreasing cost by Lawler's partition (the
generalisation of Yen's k-shortest-paths algorithm): a subproblem is "plans that start with the
prefix P and whose next action is not in F"; its best plan is P + an A* search from the state
after P that never revisits a state of P and skips the actions in F as first steps. When a
subproblem's plan P + a1..am is reported, it splits into m subproblems (P + a1..a(i-1), {ai}),
the first one keeping F. Plans are loopless (no state repeats) and end at the first goal state
they reach; plans that differ only in an action's arguments (two trajectories between the same
states) are distinct. Cost: up to m A* searches per reported plan of length m, each over the
states not on the prefix; successors (by ``Task``) and heuristic values (here) are memoised per
state, so repeated searches mostly pay for the queue operations.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable, Hashable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol

from envmanip_tamp.symbolic.problem import Problem
from envmanip_tamp.symbolic.relaxed import heuristic_for
from envmanip_tamp.symbolic.successors import GroundAction, Task, plan_text

__all__ = ["DEFAULT_MAX_EXPANSIONS", "CostVector", "Heuristic", "SearchResult", "SearchTask",
           "iter_plans", "plan_search"]

DEFAULT_MAX_EXPANSIONS = 200_000
CostVector = tuple[float, ...]
Status = Literal["solved", "unreachable", "limit"]
Heuristic = Callable[[Any], CostVector | None]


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


def _heuristic(task: SearchTask, cost, heuristic: str | Heuristic | None) -> Heuristic | None:
    if not isinstance(heuristic, str):
        return heuristic
    if not isinstance(task, Task):
        raise TypeError(f"heuristic {heuristic!r} needs a Problem or a Task, not "
                        f"{type(task).__name__}: pass a callable or None")
    return heuristic_for(heuristic, task, cost)


def _memoised(task: SearchTask, heuristic: Heuristic | None) -> Heuristic | None:
    if heuristic is None:
        return None
    values: dict[Hashable, CostVector | None] = {}

    def cached(state):
        key = task.key(state)
        if key not in values:
            values[key] = heuristic(state)
        return values[key]

    return cached


@dataclass(frozen=True, slots=True)
class _Found:
    steps: tuple[tuple[Any, Any], ...]  # (action, state after it)
    cost: CostVector


def _astar(task: SearchTask, cost: Callable[[Any], CostVector], heuristic: Heuristic | None,
           start: Any, g0: CostVector, banned: frozenset, banned_first: frozenset, budget: int,
           deadline: float | None = None) -> tuple[_Found | None, int, Status | Literal["dead-end"]]:
    """Best path from ``start`` (reached at cost ``g0``) to a goal, avoiding ``banned`` states
    and, as first step, the actions in ``banned_first``.

    Heuristic values are computed when a node is popped, not when it is generated (deferred
    evaluation): a child is queued under its parent's ``f`` (a lower bound of its own, the
    heuristic being consistent) and requeued under its true ``f`` once evaluated. Ties on
    ``f`` go to the larger ``g``, then to the newest node.
    """
    h = heuristic or (lambda state: ())
    values: dict[Hashable, CostVector | None] = {}
    counter = itertools.count(1)
    start_key = task.key(start)
    best = {start_key: g0}
    parent: dict[Hashable, tuple[Hashable, Any, Any] | None] = {start_key: None}
    h0 = values[start_key] = h(start)
    if h0 is None:
        return None, 0, "dead-end"
    heap = [(_add(g0, h0), (), 0, g0, start_key, start, True)]
    expanded = 0
    while heap:
        f, _, _, g, key, state, evaluated = heapq.heappop(heap)
        if g > best[key]:
            continue  # a stale entry: reached more cheaply since
        if deadline is not None and time.perf_counter() >= deadline:
            # every node: a heuristic value of a large problem takes milliseconds (64 of them
            # between checks ran a 5 s limit 0.7 s over)
            return None, expanded, "limit"
        if not evaluated:
            hv = values[key] = h(state)
            if hv is None:
                continue  # a dead end
            true_f = _add(g, hv)
            if true_f > f:
                heapq.heappush(heap, (true_f, tuple(-x for x in g), -next(counter), g, key,
                                      state, True))
                continue
        if task.goal_reached(state):
            return _Found(_steps_to(parent, key), g), expanded, "solved"
        if expanded >= budget:
            return None, expanded, "limit"
        expanded += 1
        _queue_successors(task, cost, state, key, f, g, banned_first if key == start_key else frozenset(),
                          banned, best, parent, values, heap, counter)
    return None, expanded, "unreachable"


def _steps_to(parent: dict[Hashable, tuple[Hashable, Any, Any] | None], key: Hashable
              ) -> tuple[tuple[Any, Any], ...]:
    """The (action, state after it) steps from the start to the state of ``key``."""
    steps = []
    while (link := parent[key]) is not None:
        key, action, after = link
        steps.append((action, after))
    return tuple(reversed(steps))


def _queue_successors(task: SearchTask, cost: Callable[[Any], CostVector], state: Any, key: Hashable,
                      f: CostVector, g: CostVector, banned_actions: frozenset, banned: frozenset,
                      best: dict, parent: dict, values: dict, heap: list, counter: Iterator[int]) -> None:
    """Queue the successors of ``state`` (popped at ``f``, reached at ``g``) that are reached
    more cheaply than before, not by an action of ``banned_actions``, not ``banned`` and not
    known dead ends: under their true ``f`` if their heuristic is known, else under the
    parent's ``f`` (deferred evaluation, see `_astar`)."""
    for action, nxt in task.successors(state):
        if action in banned_actions:
            continue
        c = cost(action)
        if any(x < 0 for x in c):
            raise ValueError(f"cost {c} of {action} has a negative component")
        nkey = task.key(nxt)
        if nkey in banned:
            continue
        g2 = _add(g, c)
        old = best.get(nkey)
        if old is not None and not g2 < old:
            continue
        known = nkey in values
        hv = values.get(nkey)
        if known and hv is None:
            continue  # a known dead end
        best[nkey] = g2
        parent[nkey] = (key, action, nxt)
        bound = _add(g2, hv) if known else max(f, g2)
        heapq.heappush(heap, (bound, tuple(-x for x in g2), -next(counter), g2, nkey, nxt, known))


def plan_search(problem: Problem | SearchTask, cost: Callable[[Any], CostVector], *,
                heuristic: str | Heuristic | None = "hmax", weight: float = 1.0,
                max_expansions: int = DEFAULT_MAX_EXPANSIONS, deadline: float | None = None) -> SearchResult:
    """A cheapest plan of ``problem`` (a :class:`Problem` or any :class:`SearchTask`).

    ``heuristic`` is a name of :data:`~envmanip_tamp.symbolic.relaxed.HEURISTICS` (built for
    the task and ``cost``; needs a Problem or a Task), a callable ``state -> cost vector |
    None`` (``None``: dead end) or ``None`` (uniform-cost search). ``weight`` > 1 makes it
    weighted A* (``f = g + weight * h``): faster, and with an admissible heuristic the plan
    costs at most ``weight`` times the optimum (lexicographically). ``max_expansions`` bounds
    the number of states expanded; ``deadline`` (a ``time.perf_counter()`` value) stops the
    search as the bound does (status ``limit``).
    """
    if weight < 1.0:
        raise ValueError(f"weight {weight} must be at least 1")
    task = _as_task(problem)
    heuristic = _heuristic(task, cost, heuristic)
    if heuristic is not None and weight != 1.0:
        inner = heuristic

        def heuristic(state):
            value = inner(state)
            return None if value is None else tuple(weight * x for x in value)

    found, expanded, status = _astar(task, cost, heuristic, task.initial_state, (),
                                     frozenset(), frozenset(), max_expansions, deadline)
    if found is None:
        return SearchResult(None, (), expanded, "limit" if status == "limit" else "unreachable",
                            _reason(status, expanded))
    plan = tuple(a for a, _ in found.steps)
    return SearchResult(plan, found.cost, expanded, "solved",
                        f"found a plan of {len(plan)} action(s) after {expanded} expansion(s)")


def _reason(status: str, expanded: int) -> str:
    if status == "dead-end":
        return ("goal unreachable: the heuristic proves the start a dead end (the goal is "
                "unreachable even in the delete relaxation)")
    if status == "limit":
        return f"expansion limit reached after {expanded} expansion(s)"
    return f"goal unreachable: search space exhausted after {expanded} expansion(s)"


def iter_plans(problem: Problem | SearchTask, cost: Callable[[Any], CostVector], *,
               heuristic: str | Heuristic | None = "hmax",
               max_expansions: int = DEFAULT_MAX_EXPANSIONS
               ) -> Iterator[SearchResult]:
    """Distinct loopless plans in nondecreasing cost (Lawler's partition; see the module doc).

    Yields solved results only; ``expanded`` is cumulative. ``max_expansions`` bounds all
    searches together; ``heuristic`` is as for :func:`plan_search`. When the enumeration
    stops, the generator's return value (the ``StopIteration.value``) is an unsolved result
    saying why: no further plan (``"unreachable"``) or the budget (``"limit"``).
    """
    task = _as_task(problem)
    heuristic = _memoised(task, _heuristic(task, cost, heuristic))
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
