"""Symbolic search on the shipped domain with hand-written problems.

The facts samplers would certify (walk paths, stances, displacements, ...) are given directly
as initial facts, so these run in milliseconds and pin down the planner's logic.
"""

from __future__ import annotations

import itertools

import pytest

from envmanip_tamp.symbolic.costs import COSTS, UnknownCostError, cost_criterion
from envmanip_tamp.symbolic.problem import make_problem
from envmanip_tamp.symbolic.search import iter_plans, plan_search
from envmanip_tamp.symbolic.state import derive
from envmanip_tamp.symbolic.successors import GroundAction, Task

DISTANCE, WORKLOAD, OBJECTS = COSTS["distance"], COSTS["workload"], COSTS["objects"]


def manipulation(obj: str, pose: str, new_pose: str, grasp: str, stance: str, end: str,
                 carry: str, tag: str) -> list[str]:
    """The certified facts of one grasp-displace-release of ``obj``."""
    return [f"(grasp-of {obj} {grasp})", f"(stance {obj} {pose} {grasp} {stance})",
            f"(reach-motion {obj} {pose} {grasp} {stance} reach_{tag})",
            f"(displacement {obj} {pose} {new_pose} {grasp} {stance} {end} {carry} move_{tag})",
            f"(release-motion {obj} {new_pose} {grasp} {end} release_{tag})"]


def trajs(*tags: str) -> str:
    return " ".join(f"reach_{t} move_{t} release_{t}" for t in tags) + " - traj"


def one_chair(domain, *, with_displacement: bool = True):
    """A chair at p0 blocks the direct path t0g; carrying it off opens the way by q2."""
    facts = ["(robot-at q0)", "(hand-empty)", "(object-at chair_1 p0)",
             "(walk-path q0 q1 t01)", "(walk-path q2 qg t2g)", "(walk-path q0 qg t0g)",
             "(path-collides t0g chair_1 p0)", "(path-collides t2g chair_1 p0)"]
    if with_displacement:
        facts += manipulation("chair_1", "p0", "p1", "g", "q1", "q2", "t12", "c")
    return make_problem(
        domain, "q0 q1 q2 qg - conf t01 t12 t2g t0g - path p0 p1 - pose g - grasp "
        f"{trajs('c')} chair_1 - chair", facts, "(robot-at qg)",
        {"(path-length t01)": 1.0, "(path-length t12)": 1.5, "(path-length t2g)": 1.0,
         "(path-length t0g)": 1.0, "(mass chair_1)": 5.0, "(workload-factor chair_1)": 1.0})


def non_monotone(domain, *, chair_movable: bool = True):
    """table_1 blocks the way to the goal; chair_2 stands on the table's carrying path.

    The robot can walk straight to the table's stance, but carrying the table is blocked until
    chair_2 is moved: the chair must be displaced first.
    """
    facts = ["(robot-at q0)", "(hand-empty)", "(object-at table_1 pt0)",
             "(object-at chair_2 pc0)", "(walk-path q0 qg t0g)", "(path-collides t0g table_1 pt0)",
             "(walk-path q0 qt t0t)", "(walk-path q0 qc t0c)", "(walk-path qc2 qt tc2t)",
             "(walk-path qt2 qg tt2g)", "(path-collides tt table_2 pt0)",
             "(path-collides tt chair_2 pc0)"]
    facts += manipulation("table_1", "pt0", "pt1", "gt", "qt", "qt2", "tt", "t")
    if chair_movable:
        facts += manipulation("chair_2", "pc0", "pc1", "gc", "qc", "qc2", "tc", "c")
    lengths = {f"(path-length {t})": 1.0 for t in ("t0g", "t0t", "t0c", "tc2t", "tt2g", "tt",
                                                    "tc")}
    return make_problem(
        domain, "q0 qc qc2 qt qt2 qg - conf t0g t0t t0c tc tc2t tt tt2g - path "
        f"pc0 pc1 pt0 pt1 - pose gc gt - grasp {trajs('t', 'c')} chair_2 - chair "
        "table_1 table_2 - table", facts, "(robot-at qg)",
        {**lengths, "(mass chair_2)": 5.0, "(workload-factor chair_2)": 1.0,
         "(mass table_1)": 30.0, "(workload-factor table_1)": 0.6})


def two_routes(domain):
    """Either displace two light chairs on a long route or one heavy table on a short one."""
    facts = ["(robot-at q0)", "(hand-empty)", "(object-at chair_a pa)", "(object-at chair_b pb)",
             "(object-at table_1 pt)",
             # route A: two light chairs on path ta, long walks
             "(walk-path q0 qa t0a)", "(walk-path qa2 qb tab)", "(walk-path qb2 qg ta)",
             "(path-collides ta chair_a pa)", "(path-collides ta chair_b pb)",
             # route B: one heavy table on path tb, short walks
             "(walk-path q0 qt t0t)", "(walk-path qt2 qg tb)", "(path-collides tb table_1 pt)"]
    facts += manipulation("chair_a", "pa", "pa2", "g", "qa", "qa2", "ca", "a")
    facts += manipulation("chair_b", "pb", "pb2", "g", "qb", "qb2", "cb", "b")
    facts += manipulation("table_1", "pt", "pt2", "g", "qt", "qt2", "ct", "t")
    lengths = {"t0a": 2.0, "tab": 2.0, "ta": 2.0, "ca": 1.0, "cb": 1.0,
               "t0t": 1.0, "tb": 1.0, "ct": 1.0}
    return make_problem(
        domain, "q0 qa qa2 qb qb2 qt qt2 qg - conf t0a tab ta ca cb t0t tb ct - path "
        f"pa pa2 pb pb2 pt pt2 - pose g - grasp {trajs('a', 'b', 't')} chair_a chair_b - chair "
        "table_1 - table", facts, "(robot-at qg)",
        {**{f"(path-length {t})": v for t, v in lengths.items()},
         "(mass chair_a)": 5.0, "(mass chair_b)": 5.0, "(mass table_1)": 30.0,
         "(workload-factor chair_a)": 1.0, "(workload-factor chair_b)": 1.0,
         "(workload-factor table_1)": 0.6})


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
                                   "displacements": 1.0, "total-cost": 6.5}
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
    result = plan_search(non_monotone(shipped_domain, chair_movable=False), DISTANCE)
    assert result.plan is None and result.status == "unreachable"
    assert "unreachable" in result.reason and result.expanded > 0


def test_unreachable_goal_reports_a_reason(shipped_domain):
    result = plan_search(one_chair(shipped_domain, with_displacement=False), WORKLOAD)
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
                     "objects": ["table_1"]}
    assert plan_search(problem, DISTANCE).cost == (3.0,)
    assert plan_search(problem, WORKLOAD).cost == (10.0, 8.0)
    assert plan_search(problem, OBJECTS).cost == (1.0, 3.0)


def test_cost_registry_rejects_unknown_names():
    assert cost_criterion("workload") is WORKLOAD
    with pytest.raises(UnknownCostError, match=r"known: \[distance, objects, workload\]"):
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


def corridor(domain, n_objects: int = 30, n_segments: int = 10):
    """A corridor of walking segments w_i -> w_(i+1); objects stand on some of them.

    Each object has a stance off the corridor, two places to go (one of which blocks the
    next segment) and a carrying path; some carrying paths cross other objects.
    """
    objects = {f"w{i}": "conf" for i in range(n_segments + 1)}
    objects.update({f"s{i}": "path" for i in range(n_segments)})
    facts = {("robot-at", "w0"), ("hand-empty",)}
    numeric = {("path-length", f"s{i}"): 1.0 for i in range(n_segments)}
    for i in range(n_segments):
        facts.add(("walk-path", f"w{i}", f"w{i + 1}", f"s{i}"))
    for k in range(n_objects):
        o, seg = f"obj{k}", k % n_segments
        kind = ("chair", "box", "trash_box", "table")[k % 4]
        objects.update({o: kind, f"a{k}": "conf", f"b{k}": "conf", f"b{k}x": "conf",
                        f"p{k}": "pose", f"p{k}ok": "pose", f"p{k}bad": "pose", f"g{k}": "grasp",
                        f"to{k}": "path", f"back{k}": "path", f"backx{k}": "path",
                        f"c{k}": "path", f"cx{k}": "path",
                        **{f"{x}{k}": "traj" for x in ("r", "m", "mx", "l", "lx")}})
        facts |= {("object-at", o, f"p{k}"), ("grasp-of", o, f"g{k}"),
                  ("walk-path", f"w{seg}", f"a{k}", f"to{k}"),
                  ("walk-path", f"b{k}", f"w{seg}", f"back{k}"),
                  ("walk-path", f"b{k}x", f"w{seg + 1}", f"backx{k}"),
                  ("stance", o, f"p{k}", f"g{k}", f"a{k}"),
                  ("reach-motion", o, f"p{k}", f"g{k}", f"a{k}", f"r{k}"),
                  ("displacement", o, f"p{k}", f"p{k}ok", f"g{k}", f"a{k}", f"b{k}", f"c{k}",
                   f"m{k}"),
                  ("displacement", o, f"p{k}", f"p{k}bad", f"g{k}", f"a{k}", f"b{k}x",
                   f"cx{k}", f"mx{k}"),
                  ("release-motion", o, f"p{k}ok", f"g{k}", f"b{k}", f"l{k}"),
                  ("release-motion", o, f"p{k}bad", f"g{k}", f"b{k}x", f"lx{k}")}
        if k % 3 == 0:  # a third of the objects stand on the corridor
            facts.add(("path-collides", f"s{seg}", o, f"p{k}"))
        if seg + 1 < n_segments:  # the nearer place blocks the next segment
            facts.add(("path-collides", f"s{seg + 1}", o, f"p{k}bad"))
        if k % 5 == 1:  # some carrying paths cross another object
            other = (k + 1) % n_objects
            facts.add(("path-collides", f"c{k}", f"obj{other}", f"p{other}"))
        numeric |= {("path-length", f"to{k}"): 0.5, ("path-length", f"back{k}"): 0.5,
                    ("path-length", f"backx{k}"): 0.5, ("path-length", f"c{k}"): 1.0,
                    ("path-length", f"cx{k}"): 0.6, ("mass", o): 3.0 + k % 7,
                    ("workload-factor", o): 1.0 if k % 2 else 0.6}
    return make_problem(domain, objects, facts, f"(robot-at w{n_segments})", numeric)


def test_a_larger_problem_solves(shipped_domain):
    problem = corridor(shipped_domain)
    assert len(problem.init) > 300
    assert sum(1 for t in problem.objects.values() if t in ("chair", "box", "trash_box",
                                                             "table")) == 30
    for criterion in COSTS.values():
        result = plan_search(problem, criterion)
        assert result.solved, result.reason
        displaced = {a.args[0] for a in result.plan if a.name == "displace"}
        # the objects standing on the corridor are moved, and obj7 and obj22 first, as they
        # stand on the carrying paths of obj6 and obj21
        assert displaced == {f"obj{k}" for k in (*range(0, 30, 3), 7, 22)}
        order = [a.args[0] for a in result.plan if a.name == "displace"]
        assert order.index("obj7") < order.index("obj6")
        assert order.index("obj22") < order.index("obj21")
