"""Symbolic search on the shipped domain with hand-written problems.

The facts samplers would certify (walk paths, stances, displacements, ...) are given directly
as initial facts, so these run in milliseconds and pin down the planner's logic.
"""

from __future__ import annotations

import itertools
from typing import ClassVar

import pytest
from symbolic_problems import corridor, non_monotone, one_chair, two_routes

from envmanip_tamp.symbolic.costs import COSTS, UnknownCostError, cost_criterion
from envmanip_tamp.symbolic.problem import make_problem
from envmanip_tamp.symbolic.search import iter_plans, plan_search
from envmanip_tamp.symbolic.state import derive
from envmanip_tamp.symbolic.successors import GroundAction, Task

DISTANCE, WORKLOAD, OBJECTS = COSTS["distance"], COSTS["workload"], COSTS["objects"]


def texts(plan) -> list[str]:
    return [str(a) for a in plan]


# ------------------------------------------------------------------------------- plans


def test_walk_grasp_displace_release_walk(shipped_domain):
    result = plan_search(one_chair(shipped_domain), DISTANCE)
    assert result.status == "solved" and result.solved
    assert texts(result.plan) == [
        "(walk q0 q1 t01)", "(grasp chair_1 p0 g q1 reach_c)",
        "(displace chair_1 p0 p1 g q1 q2 t12 move_c)", "(release chair_1 p1 g q2 release_c)",
        "(walk q2 qg t2g)"]
    assert result.cost == (3.5,)
    assert result.text().splitlines()[0] == "(walk q0 q1 t01)"
    displace = result.plan[2]
    assert displace.increments == {"walk-distance": 1.5, "workload": 5.0,
                                   "displacements": 1.0, "execution-time": 9.0, "total-cost": 6.5}
    assert ("object-at", "chair_1", "p1") in displace.adds
    assert ("object-at", "chair_1", "p0") in displace.deletes


def test_path_blocked_forbids_the_direct_walk(shipped_domain):
    problem = one_chair(shipped_domain)
    task = Task(problem)
    init = task.initial_state
    assert derive(init, task.static) == {("path-blocked", "t0g"), ("path-blocked", "t2g")}
    assert texts(task.applicable(init)) == ["(walk q0 q1 t01)"]
    # without the chair in the way the direct walk is the plan
    free = make_problem(shipped_domain, problem.objects,
                        problem.init - {("object-at", "chair_1", "p0")}
                        | {("object-at", "chair_1", "p1")}, problem.goal, problem.numeric)
    assert texts(plan_search(free, DISTANCE).plan) == ["(walk q0 qg t0g)"]


def test_non_monotone_displaces_the_chair_first(shipped_domain):
    problem = non_monotone(shipped_domain)
    task = Task(problem)
    # carrying the table is blocked by the chair (not by the table itself, nor by table_2,
    # which stands nowhere)
    assert ("carry-blocked", "tt", "table_1") in derive(task.initial_state, task.static)
    result = plan_search(problem, DISTANCE)
    assert result.solved
    names = [(a.name, a.args[0]) for a in result.plan if a.name == "displace"]
    assert names == [("displace", "chair_2"), ("displace", "table_1")]
    assert texts(result.plan)[-1] == "(walk qt2 qg tt2g)"


def test_non_monotone_without_moving_the_chair_is_unreachable(shipped_domain):
    problem = non_monotone(shipped_domain, chair_movable=False)
    blind = plan_search(problem, DISTANCE, heuristic=None)
    assert blind.plan is None and blind.status == "unreachable"
    assert "exhausted" in blind.reason and blind.expanded > 0
    # the relaxation already sees that the table cannot be carried: nothing is expanded
    relaxed = plan_search(problem, DISTANCE)
    assert relaxed.status == "unreachable" and relaxed.expanded == 0
    assert "dead end" in relaxed.reason


def test_unreachable_goal_reports_a_reason(shipped_domain):
    result = plan_search(one_chair(shipped_domain, with_displacement=False), WORKLOAD,
                         heuristic="blind")
    assert result.plan is None
    assert result.status == "unreachable"
    assert "exhausted" in result.reason


def test_expansion_limit_is_a_status(shipped_domain):
    result = plan_search(non_monotone(shipped_domain), DISTANCE, max_expansions=2)
    assert result.plan is None and result.status == "limit" and "limit" in result.reason


def test_cost_criteria_choose_different_plans(shipped_domain):
    problem = two_routes(shipped_domain)
    moved = {}
    for name, criterion in COSTS.items():
        result = plan_search(problem, criterion)
        moved[name] = sorted(a.args[0] for a in result.plan if a.name == "displace")
    assert moved == {"distance": ["table_1"], "workload": ["chair_a", "chair_b"],
                     "objects": ["table_1"], "time": ["table_1"]}
    assert plan_search(problem, DISTANCE).cost == (3.0,)
    assert plan_search(problem, WORKLOAD).cost == (10.0, 8.0)
    assert plan_search(problem, OBJECTS).cost == (1.0, 3.0)


def test_cost_registry_rejects_unknown_names():
    assert cost_criterion("workload") is WORKLOAD
    with pytest.raises(UnknownCostError, match=r"known: \[distance, objects, time, workload\]"):
        cost_criterion("energy")
    assert WORKLOAD(GroundAction("walk", ("a",), increments={"walk-distance": 2.0})) == (0.0, 2.0)
    assert WORKLOAD.zero == (0.0, 0.0)


def test_a_heuristic_keeps_the_optimal_plan(shipped_domain):
    problem = two_routes(shipped_domain)
    plain = plan_search(problem, WORKLOAD)

    def displaced_lower_bound(state):  # consistent: 0 or a true lower bound on the rest
        return (0.0, 0.0 if ("robot-at", "qg") in state.atoms else 1.0)

    guided = plan_search(problem, WORKLOAD, heuristic=displaced_lower_bound)
    assert guided.cost == plain.cost and texts(guided.plan) == texts(plain.plan)


# ------------------------------------------------------------------------- enumeration


def all_loopless_plans(task, cost, limit=10_000):
    """Brute force: every loopless plan ending at its first goal state, with its cost."""
    out = []

    def dfs(state, seen, plan, g):
        if task.goal_reached(state):
            out.append((g, tuple(plan)))
            return
        for action, nxt in task.successors(state):
            if task.key(nxt) not in seen:
                c = cost(action)
                dfs(nxt, seen | {task.key(nxt)}, [*plan, action],
                    tuple(x + y for x, y in itertools.zip_longest(g, c, fillvalue=0.0)))
        assert len(out) < limit

    dfs(task.initial_state, {task.key(task.initial_state)}, [], ())
    return out


@pytest.mark.parametrize("build", [two_routes, non_monotone, one_chair])
@pytest.mark.parametrize("criterion", ["distance", "workload"])
def test_iter_plans_yields_every_plan_in_nondecreasing_cost(shipped_domain, build, criterion):
    task = Task(build(shipped_domain))
    cost = COSTS[criterion]
    results = list(iter_plans(task, cost))
    costs = [r.cost for r in results]
    assert costs == sorted(costs)
    plans = [r.plan for r in results]
    assert len(set(plans)) == len(plans)
    brute = all_loopless_plans(task, cost)
    assert sorted(texts(p) for _, p in brute) == sorted(texts(p) for p in plans)
    assert [pytest.approx(c) for c in sorted(c for c, _ in brute)] == costs
    assert results[0].cost == plan_search(task, cost).cost


def test_iter_plans_distinguishes_alternative_trajectories(shipped_domain):
    problem = one_chair(shipped_domain)
    problem = problem.with_facts([("reach-motion", "chair_1", "p0", "g", "q1", "reach_x")],
                                 objects={"reach_x": "traj"})
    plans = list(iter_plans(problem, DISTANCE))
    assert [r.cost for r in plans] == [(3.5,), (3.5,)]
    assert {r.plan[1].args[-1] for r in plans} == {"reach_c", "reach_x"}


def test_iter_plans_reports_why_it_stopped(shipped_domain):
    gen = iter_plans(one_chair(shipped_domain, with_displacement=False), DISTANCE)
    with pytest.raises(StopIteration) as stop:
        next(gen)
    assert stop.value.value.status == "unreachable"
    limited = iter_plans(two_routes(shipped_domain), DISTANCE, max_expansions=15)
    results = []
    while True:
        try:
            results.append(next(limited))
        except StopIteration as end:
            assert end.value.status == "limit"
            break
    assert all(r.solved for r in results)


# ----------------------------------------------------------------------- a larger problem


NEEDED = {f"obj{k}" for k in (*range(0, 30, 3), 16, 26)}  # see below


def check_corridor_plan(result, exact: bool) -> None:
    """Every third object stands on the corridor and is moved; obj16 stands on every carrying
    path of obj6 and obj26 on those of obj16, so obj26, obj16 and obj6 move in that order."""
    assert result.solved, result.reason
    order = [a.args[0] for a in result.plan if a.name == "displace"]
    assert set(order) == NEEDED if exact else set(order) >= NEEDED
    assert order.index("obj26") < order.index("obj16") < order.index("obj6")


@pytest.mark.parametrize("blocking_places", [False, True])
def test_a_larger_problem_solves(shipped_domain, blocking_places):
    problem = corridor(shipped_domain, blocking_places=blocking_places)
    assert len(problem.init) > 300
    assert sum(1 for t in problem.objects.values() if t in ("chair", "box", "trash_box",
                                                             "table")) == 30
    for criterion in COSTS.values():
        # weighted A*: at most 1.5 times the optimal cost, with far fewer expansions
        check_corridor_plan(plan_search(problem, criterion, weight=1.5), exact=False)


@pytest.mark.parametrize("criterion", ["workload", "objects"])
def test_a_larger_problem_solves_optimally(shipped_domain, criterion):
    problem = corridor(shipped_domain, blocking_places=True)
    result = plan_search(problem, COSTS[criterion])
    check_corridor_plan(result, exact=True)
    assert result.cost[0] == {"workload": 54.6, "objects": 12.0}[criterion]


class Graph:
    """A toy task over the search protocol: states are node names, actions edge tuples."""

    initial_state = "a"
    edges: ClassVar[dict] = {"a": [("b", (1.0, 5.0)), ("c", (1.0, 1.0))], "b": [("d", (0.0, 0.0))],
                             "c": [("d", (0.0, 1.0))], "d": []}

    def goal_reached(self, state):
        return state == "d"

    def successors(self, state):
        return [((state, nxt, c), nxt) for nxt, c in self.edges[state]]

    def key(self, state):
        return state


def test_searches_run_on_any_task_of_the_protocol():
    cost = lambda edge: edge[2]
    result = plan_search(Graph(), cost, heuristic=None)
    assert [e[:2] for e in result.plan] == [("a", "c"), ("c", "d")] and result.cost == (1.0, 2.0)
    assert [r.cost for r in iter_plans(Graph(), cost, heuristic=None)] == [(1.0, 2.0),
                                                                           (1.0, 5.0)]
    with pytest.raises(TypeError, match="needs a Problem or a Task"):
        plan_search(Graph(), cost)
