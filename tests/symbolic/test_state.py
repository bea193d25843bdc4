"""Problems, states, derived predicates, formulas, successors and the relaxed heuristics."""

from __future__ import annotations

import itertools
import random
from pathlib import Path

import pytest
from symbolic_problems import non_monotone, one_chair, two_routes

from envmanip_tamp.errors import InputError
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic import parse_domain
from envmanip_tamp.symbolic.costs import COSTS
from envmanip_tamp.symbolic.problem import (
    make_problem,
    parse_ground_atom,
    parse_ground_goal,
    parse_objects,
)
from envmanip_tamp.symbolic.relaxed import (
    HEURISTICS,
    UnknownHeuristicError,
    heuristic_for,
)
from envmanip_tamp.symbolic.search import plan_search
from envmanip_tamp.symbolic.state import Facts, State, derive, holds
from envmanip_tamp.symbolic.successors import Task

FIXTURES = Path(__file__).parent / "fixtures"

REACH = """
(define (domain reach)
  (:requirements :strips :typing :derived-predicates :negative-preconditions
                 :existential-preconditions)
  (:types node movable)
  (:predicates (edge ?a ?b - node) (open ?a - node) (connected ?a ?b - node) (at ?a - node)
               (isolated ?a - node))
  (:derived (connected ?a ?b - node)
    (or (and (edge ?a ?b) (open ?b))
        (exists (?c - node) (and (connected ?a ?c) (edge ?c ?b) (open ?b)))))
  (:derived (isolated ?a - node) (not (exists (?b - node) (connected ?a ?b))))
  (:action jump :parameters (?a ?b - node)
    :precondition (and (at ?a) (connected ?a ?b))
    :effect (and (not (at ?a)) (at ?b)))
  (:action toggle :parameters (?a - node)
    :precondition (not (open ?a))
    :effect (open ?a)))
"""


@pytest.fixture(scope="module")
def reach(tmp_path_factory):
    path = tmp_path_factory.mktemp("reach") / "reach.pddl"
    path.write_text(REACH)
    return parse_domain(path)


# ------------------------------------------------------------------------------ problems


def test_helpers_parse_the_short_forms():
    assert parse_objects("q0 q1 - conf chair_1 - chair x") == {
        "q0": "conf", "q1": "conf", "chair_1": "chair", "x": "object"}
    assert parse_ground_atom("(Walk-Path q0 q1 t)") == ("walk-path", "q0", "q1", "t")
    assert parse_ground_goal("(and (robot-at qg) (not (= a b)))") == m.And((
        m.Atom("robot-at", ("qg",)), m.Not(m.Equals("a", "b"))))


def test_problem_validation_reports_every_problem(shipped_domain):
    with pytest.raises(InputError) as error:
        make_problem(shipped_domain, "q0 - conf c - chiar",
                     ["(robot-at q0)"], "(robot-at q0)", source="scene.yaml")
    assert "type 'chiar' of object 'c' is not in the domain's types" in str(error.value)
    assert "did you mean 'chair'" in str(error.value)
    with pytest.raises(InputError) as error:
        make_problem(shipped_domain, "q0 - conf p0 - pose c - chair",
                     ["(robot-at p0)", "(object-at c)", "(robot-at q9)", "(path-blocked t)",
                      "(robot-ta q0)"], "(robot-at qq)", {"(mass c)": 1.0, "(mas c)": 2.0},
                     source="scene.yaml")
    text = str(error.value)
    assert len(error.value.problems) == 7
    assert all(p.file == "scene.yaml" for p in error.value.problems)
    for part in ("(robot-at p0): argument 1 'p0' is a 'pose', not a 'conf'",
                 "'object-at' takes 2 argument(s), got 1",
                 "argument 1 'q9' is not an object of the problem",
                 "'path-blocked' is a derived predicate", "unknown predicate 'robot-ta'",
                 "unknown function ('mas',)", "goal atom (robot-at qq)"):
        assert part in text


def test_problem_queries_and_copies(shipped_domain):
    problem = one_chair(shipped_domain)
    assert problem.objects_of_type("movable") == ("chair_1",)
    assert problem.is_of_type("chair_1", "movable") and not problem.is_of_type("q0", "pose")
    assert problem.metric_fluents() == ("displacements", "execution-time", "total-cost", "walk-distance",
                                        "workload")
    more = problem.with_facts([("walk-path", "q1", "qg", "t1g")], {("path-length", "t1g"): 2.0},
                              {"t1g": "path"})
    assert ("walk-path", "q1", "qg", "t1g") in more.init and more.numeric[("path-length",
                                                                             "t1g")] == 2.0


# --------------------------------------------------------------------- derived predicates


def test_lazy_derived_atoms_agree_with_the_full_fixpoint(shipped_domain):
    rng = random.Random(3)
    for build in (one_chair, non_monotone, two_routes):
        task = Task(build(shipped_domain))
        problem = task.problem
        movables = problem.objects_of_type("movable")
        poses = problem.objects_of_type("pose")
        for _ in range(20):
            atoms = {("object-at", o, rng.choice(poses)) for o in movables}
            state = State(frozenset(atoms))
            full = derive(state, task.static)
            facts = Facts(state, task.static)  # fresh: nothing materialised yet
            for path in problem.objects_of_type("path"):
                assert facts.contains("path-blocked", (path,)) == (
                    ("path-blocked", path) in full)
                for o in movables:
                    assert facts.contains("carry-blocked", (path, o)) == (
                        ("carry-blocked", path, o) in full)


def test_recursive_derived_predicates_reach_a_fixpoint(reach):
    problem = make_problem(
        reach, "a b c d e - node",
        ["(at a)", "(edge a b)", "(edge b c)", "(edge c d)", "(edge d a)", "(open b)",
         "(open c)", "(open d)"], "(at d)")
    task = Task(problem)
    init = task.initial_state
    derived = derive(init, task.static)
    connected = {a[1:] for a in derived if a[0] == "connected"}
    # a -> b -> c -> d -> a, a closed: paths may enter b, c and d only
    assert connected == {("a", "b"), ("a", "c"), ("a", "d"), ("b", "c"), ("b", "d"), ("c", "d")}
    assert {a[1] for a in derived if a[0] == "isolated"} == {"d", "e"}
    facts = Facts(init, task.static)
    assert facts.contains("isolated", ("e",)) and not facts.contains("isolated", ("a",))
    jumps = sorted(str(a) for a in task.applicable(init) if a.name == "jump")
    assert jumps == ["(jump a b)", "(jump a c)", "(jump a d)"]
    assert [str(a) for a in plan_search(problem, lambda a: (1.0,)).plan] == ["(jump a d)"]


def test_negation_through_recursion_is_rejected(tmp_path):
    path = tmp_path / "loop.pddl"
    path.write_text(REACH.replace(
        "(:derived (isolated ?a - node) (not (exists (?b - node) (connected ?a ?b))))",
        "(:derived (isolated ?a - node) (not (connected ?a ?a)))\n"
        "  (:derived (connected ?a ?b - node) (isolated ?a))"))
    problem = make_problem(parse_domain(path), "a - node", ["(at a)"], "(at a)")
    with pytest.raises(InputError, match="not stratified"):
        Task(problem)


# ------------------------------------------------------------------------------ formulas


def test_holds_evaluates_every_connective(shipped_domain):
    task = Task(one_chair(shipped_domain))
    state, static = task.initial_state, task.static
    goal = parse_ground_goal
    assert holds(goal("(and (robot-at q0) (not (robot-at q1)))"), {}, state, static)
    assert holds(goal("(or (robot-at q1) (path-blocked t0g))"), {}, state, static)
    assert not holds(m.Imply(m.Atom("hand-empty", ()), m.Atom("robot-at", ("q2",))), {},
                     state, static)
    assert holds(m.Atom("robot-at", ("?q",)), {"?q": "q0"}, state, static)
    somewhere = m.Exists((m.Variable("?p", "pose"),), m.Atom("object-at", ("chair_1", "?p")))
    assert holds(somewhere, {}, state, static)
    everywhere = m.ForAll((m.Variable("?p", "pose"),), m.Atom("object-at", ("chair_1", "?p")))
    assert not holds(everywhere, {}, state, static)
    # a quantified variable shadows a bound one of the same name
    assert holds(m.Exists((m.Variable("?q", "conf"),), m.Atom("robot-at", ("?q",))),
                 {"?q": "q2"}, state, static)
    assert holds(m.Equals("?a", "q0"), {"?a": "q0"}, state, static)
    with pytest.raises(ValueError, match="not bound"):
        holds(m.Atom("robot-at", ("?q",)), {}, state, static)


def test_quantified_goals_plan(shipped_domain):
    problem = one_chair(shipped_domain)
    goal = m.And((m.ForAll((m.Variable("?o", "movable"),), m.Atom("displaced", ("?o",))),
                  m.Exists((m.Variable("?q", "conf"),),
                           m.And((m.Atom("robot-at", ("?q",)), m.Atom("hand-empty", ()))))))
    problem = make_problem(shipped_domain, problem.objects, problem.init, goal,
                           problem.numeric)
    plan = plan_search(problem, COSTS["distance"]).plan
    assert [a.name for a in plan] == ["walk", "grasp", "displace", "release"]


# ------------------------------------------------------------- successors: ADL features


def test_adl_preconditions_and_effects():
    domain = parse_domain(FIXTURES / "features.pddl")
    facts = ["(at home)", "(near home a)", "(near a b)", "(on c1 home)", "(on c1 a)",
             "(on m1 b)", "(free b)"]
    problem = make_problem(domain, "a b - place c1 - crate m1 - movable", facts, "(at b)")
    task = Task(problem)
    init = task.initial_state
    (move,) = task.applicable(init)
    assert str(move) == "(move home a)"
    assert move.adds == {("at", "a"), ("marked", "c1")}  # forall + when: only c1 is on home
    assert move.increments == {"total-cost": 5.5}
    after = task.apply(init, move)
    assert after.atoms == {("at", "a"), ("marked", "c1")} and after.metrics == (5.5,)
    # (move a b): b is not clear (m1 is on it) and (imply (free b) (at home)) fails
    assert task.applicable(after) == ()
    assert plan_search(problem, COSTS["distance"]).status == "unreachable"
    cleared = make_problem(domain, problem.objects, set(problem.init) - {("on", "m1", "b")},
                           "(at b)")
    result = plan_search(cleared, lambda a: (a.increments.get("total-cost", 0.0),))
    assert [str(a) for a in result.plan] == ["(move home a)", "(move a b)"]
    assert result.cost == (11.0,)


def test_an_undefined_numeric_fact_is_an_input_error(shipped_domain):
    problem = one_chair(shipped_domain)
    numeric = dict(problem.numeric)
    del numeric[("path-length", "t01")]
    broken = make_problem(shipped_domain, problem.objects, problem.init, problem.goal, numeric)
    with pytest.raises(InputError, match=r"numeric fact \(path-length t01\) is undefined"):
        plan_search(broken, COSTS["distance"], heuristic=None)


# ------------------------------------------------------------------------- heuristics


def optimal_costs(task, cost):
    """Exact cost-to-go of every reachable state, by blind search from each."""
    states, frontier = {task.key(task.initial_state): task.initial_state}, [task.initial_state]
    while frontier:
        for _, nxt in task.successors(frontier.pop()):
            if task.key(nxt) not in states:
                states[task.key(nxt)] = nxt
                frontier.append(nxt)
    problem = task.problem
    static = {a for a in problem.init if a[0] in task.static.static_predicates}
    out = {}
    for key, state in states.items():
        sub = make_problem(problem.domain, problem.objects, static | state.atoms, problem.goal,
                           problem.numeric)
        result = plan_search(sub, cost, heuristic=None)
        out[key] = result.cost if result.solved else None
    return states, out


@pytest.mark.parametrize("build", [one_chair, non_monotone, two_routes])
@pytest.mark.parametrize("criterion", sorted(COSTS))
def test_hmax_never_overestimates(shipped_domain, build, criterion):
    task = Task(build(shipped_domain))
    cost = COSTS[criterion]
    h = heuristic_for("hmax", task, cost)
    states, exact = optimal_costs(task, cost)
    for key, state in states.items():
        value = h(state)
        if exact[key] is None:
            continue  # a dead end: any value (None included) is admissible
        assert value is not None
        padded = tuple(itertools.islice(itertools.chain(exact[key], itertools.repeat(0.0)),
                                        len(value)))
        assert value <= tuple(x + 1e-9 for x in padded)


@pytest.mark.parametrize("name", sorted(HEURISTICS))
def test_every_heuristic_finds_a_plan(shipped_domain, name):
    problem = two_routes(shipped_domain)
    result = plan_search(problem, COSTS["workload"], heuristic=name)
    assert result.solved
    if name in ("blind", "hmax"):
        assert result.cost == (10.0, 8.0)


def test_weighted_search_and_unknown_heuristics(shipped_domain):
    problem = two_routes(shipped_domain)
    assert plan_search(problem, COSTS["distance"], weight=3.0).solved
    with pytest.raises(ValueError, match="at least 1"):
        plan_search(problem, COSTS["distance"], weight=0.5)
    with pytest.raises(UnknownHeuristicError, match=r"known: \[blind, ff, hadd, hmax\]"):
        plan_search(problem, COSTS["distance"], heuristic="lmcut")


def test_a_too_large_relaxation_degrades_to_blind(shipped_domain, monkeypatch):
    from envmanip_tamp.symbolic import relaxed

    monkeypatch.setattr(relaxed, "MAX_GROUND_ACTIONS", 2)
    task = Task(two_routes(shipped_domain))
    h = relaxed.HMax(task, COSTS["workload"])
    assert h.degraded and h(task.initial_state) == ()
    assert plan_search(task, COSTS["workload"], heuristic=h).cost == (10.0, 8.0)
