"""The task graph's route search (`RouteSearch`): every chordless simple route, cheapest first,
without generating the routes with chords; prefixes ruled out by failed refinements are skipped."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest

from envmanip_tamp.samplers.base import TimeLimitReached
from envmanip_tamp.strategies.task_graph_routes import GOAL, START, RouteSearch


def random_graph(seed: int, n: int = 9, p: float = 0.35) -> nx.DiGraph:
    """A random task-graph-like digraph: symmetric arcs between objects, none into start or out of goal."""
    rng = np.random.default_rng(seed)
    nodes = [START, *(f"o{i}" for i in range(n)), GOAL]
    graph = nx.DiGraph()
    graph.add_nodes_from(nodes)
    for a, b in itertools.combinations(nodes, 2):
        if {a, b} == {START, GOAL} and rng.random() < 0.7:
            continue
        if rng.random() < p:
            for u, v in ((a, b), (b, a)):
                if u != GOAL and v != START:
                    graph.add_edge(u, v, distance=float(rng.uniform(0.5, 5.0)))
    return graph


def has_chord(graph: nx.DiGraph, path: list[str]) -> bool:
    position = {n: k for k, n in enumerate(path)}
    return any(position.get(w, -1) > k + 1 for k, u in enumerate(path) for w in graph.successors(u))


def reference_routes(graph: nx.DiGraph) -> list[tuple[tuple[str, ...], float]]:
    """Every chordless simple route by brute force (networkx's simple paths, filtered)."""
    if not nx.has_path(graph, START, GOAL):
        return []
    out = []
    for path in nx.all_simple_paths(graph, START, GOAL):
        if not has_chord(graph, path):
            out.append((tuple(path[1:-1]), sum(graph.edges[u, v]["distance"] for u, v in itertools.pairwise(path))))
    return sorted(out, key=lambda r: r[1])


@pytest.mark.parametrize("seed", range(12))
def test_every_chordless_route_comes_once_in_nondecreasing_cost(seed):
    graph = random_graph(seed)
    found = list(RouteSearch(graph, "distance"))
    expected = reference_routes(graph)
    assert sorted(r for r, _ in found) == sorted(r for r, _ in expected)
    costs = [c for _, c in found]
    assert costs == sorted(costs)
    for objects, cost in found:
        path = [START, *objects, GOAL]
        assert not has_chord(graph, path)
        assert cost == pytest.approx(sum(graph.edges[u, v]["distance"] for u, v in itertools.pairwise(path)))


@pytest.mark.parametrize("seed", range(6))
def test_without_the_chord_rule_every_simple_route_comes(seed):
    graph = random_graph(seed, n=7)
    found = sorted(r for r, _ in RouteSearch(graph, "distance", chordless=False))
    expected = sorted(tuple(p[1:-1]) for p in nx.all_simple_paths(graph, START, GOAL)) if nx.has_path(
        graph, START, GOAL) else []
    assert found == expected


def test_a_rejected_prefix_skips_every_route_that_begins_with_it():
    graph = random_graph(3, n=8, p=0.5)
    every = list(RouteSearch(graph, "distance"))
    assert len(every) >= 3
    prefix = every[0][0][:1]
    search = RouteSearch(graph, "distance")
    routes = iter(search)
    first = next(routes)
    search.reject(prefix)
    rest = [first, *routes]
    assert all(r[:len(prefix)] != prefix for r, _ in rest[1:])
    assert {r for r, _ in rest[1:]} == {r for r, _ in every if r[:len(prefix)] != prefix}


def rooms_graph(rooms: int, per_room: int) -> nx.DiGraph:
    """A building of rooms in a row: every object of a room touches every other (one free region),
    one door object joins each pair of neighbouring rooms; start in the first room, goal in the last."""
    graph = nx.DiGraph()
    members: list[list[str]] = [[f"r{r}_{k}" for k in range(per_room)] for r in range(rooms)]
    members[0].append(START)
    members[-1].append(GOAL)
    for r in range(rooms - 1):
        door = f"door_{r}"
        members[r].append(door)
        members[r + 1].append(door)
    for group in members:
        for a, b in itertools.permutations(group, 2):
            if a != GOAL and b != START:
                graph.add_edge(a, b, distance=1.0)
    return graph


def test_the_next_route_comes_after_few_steps_on_a_dense_300_object_graph():
    # 3 rooms of 100 objects: the routes with chords are astronomically many; the search never builds them
    graph = rooms_graph(3, 100)
    search = RouteSearch(graph, "distance")
    first = list(itertools.islice(search, 5))
    assert first[0][0] == ("door_0", "door_1")
    assert search.looked_at < 5000  # a count of partial routes, not a time
    assert [c for _, c in first] == sorted(c for _, c in first)


def test_a_past_deadline_stops_the_search():
    graph = rooms_graph(3, 60)
    search = RouteSearch(graph, "distance", chordless=False, deadline=0.0)
    with pytest.raises(TimeLimitReached):
        list(itertools.islice(search, 100000))


def test_no_route_when_goal_is_unreachable():
    graph = nx.DiGraph()
    graph.add_edge(START, "a", distance=1.0)
    graph.add_node(GOAL)
    assert list(RouteSearch(graph, "distance")) == []
