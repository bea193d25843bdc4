"""The environment manipulation task graph on the shipped scenes (real grids, no mocks):
its first routes are the catalogue's expected displacements, routes come cheapest first,
and the graph never routes through an object that the route could skip."""

from __future__ import annotations

import itertools
import time
from functools import cache

import networkx as nx
import pytest

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.strategies.task_graph_model import (
    ARC_COSTS,
    GOAL,
    START,
    Route,
    TaskGraph,
    build_task_graph,
    routes,
)
from envmanip_tamp.symbolic.costs import UnknownCostError
from tests.conftest import DOMAIN, SCENES
from tests.test_catalogue import ENTRIES, HEADINGS, RESOLUTION

BUILD_SECONDS: dict[str, float] = {}


@cache
def task_graph(name: str) -> TaskGraph:
    scene = load_inputs(DOMAIN, SCENES / name).scene
    t0 = time.perf_counter()
    tg = build_task_graph(scene, resolution=RESOLUTION, headings=HEADINGS)
    BUILD_SECONDS[name] = time.perf_counter() - t0
    return tg


def first_route(name: str, cost: str) -> Route:
    return next(routes(task_graph(name), cost))


def test_nodes_are_start_every_movable_and_goal():
    tg = task_graph("paper_lab.yaml")
    scene = load_inputs(DOMAIN, SCENES / "paper_lab.yaml").scene
    assert tg.nodes == (START, *(o.name for o in scene.movable), GOAL)
    assert set(tg.graph.nodes) == set(tg.nodes)
    assert tg.graph.in_degree(START) == 0 and tg.graph.out_degree(GOAL) == 0
    assert all(set(tg.graph.edges[e]) >= set(ARC_COSTS) for e in tg.graph.edges)


def test_arcs_join_exactly_the_nodes_that_touch_a_common_region():
    tg = task_graph("paper_lab.yaml")
    for u, v in itertools.permutations(tg.nodes, 2):
        expected = bool(tg.regions[u] & tg.regions[v]) and u != GOAL and v != START
        assert tg.graph.has_edge(u, v) == expected, (u, v)


@pytest.mark.parametrize("cost,expected", [
    ("distance", ("brown_box_5", "red_chair_2", "red_chair_3")),
    ("workload", ("blue_trash_box_7", "red_chair_3")),
    ("objects", ("blue_trash_box_7", "red_chair_3")),
])
def test_paper_lab_first_routes_are_the_papers_figures_12_and_13(cost, expected):
    assert first_route("paper_lab.yaml", cost).objects == expected
    assert tuple(ENTRIES["paper_lab.yaml"]["expected"][cost]["displaced_order"]) == expected


def test_paper_lab_route_costs():
    assert first_route("paper_lab.yaml", "workload").cost == pytest.approx(5.0, abs=0.05)
    # the geodesic walk of the shortest route (catalogue: 7.5 m), not the straight line
    assert first_route("paper_lab.yaml", "distance").cost == pytest.approx(7.5, abs=0.5)


@pytest.mark.parametrize("name,cost", [(n, c) for n, e in sorted(ENTRIES.items())
                                       if e["strategies"]["task-graph"] == "solved" for c in e["expected"]])
def test_first_route_displaces_the_catalogues_set(name, cost):
    outcome = ENTRIES[name]["expected"][cost]
    route = first_route(name, cost)
    assert set(route.objects) == set(outcome["displaced_set"])
    if "displaced_order" in outcome:
        assert list(route.objects) == outcome["displaced_order"]


def test_start_and_goal_in_one_region_first_route_displaces_nothing():
    tg = task_graph("free_walk.yaml")
    assert tg.regions[START] & tg.regions[GOAL]
    for cost in ARC_COSTS:
        assert first_route("free_walk.yaml", cost).objects == ()


def test_two_routes_distance_and_workload_disagree():
    assert first_route("two_routes.yaml", "distance").objects == ("table_1",)
    assert first_route("two_routes.yaml", "workload").objects == ("chair_1", "chair_2")
    assert first_route("two_routes.yaml", "objects").objects == ("table_1",)


def test_unsolvable_has_no_route_at_all():
    tg = task_graph("unsolvable.yaml")
    assert not nx.has_path(tg.graph, START, GOAL)
    for cost in ARC_COSTS:
        assert list(routes(tg, cost)) == []
        assert list(routes(tg, cost, chordless=False)) == []


def test_non_monotone_routes_never_contain_the_chair_that_blocks_nothing():
    tg = task_graph("non_monotone.yaml")
    for cost in ARC_COSTS:
        found = list(routes(tg, cost))
        assert [r.objects for r in found] == [("table_1",)]
    # the graph does reach chair_1 (start -> chair_1 -> table_1 -> goal is a simple path), but
    # start -> table_1 skips it: the chordless filter is what keeps it off every route
    assert ("chair_1", "table_1") in [r.objects for r in routes(tg, "distance", chordless=False)]


@pytest.mark.parametrize("name", sorted(ENTRIES))
def test_every_route_is_chordless_and_walks_through_shared_regions(name):
    tg = task_graph(name)
    for route in itertools.islice(routes(tg, "distance"), 20):
        path = (START, *route.objects, GOAL)
        for a, b in itertools.pairwise(path):
            assert tg.regions[a] & tg.regions[b]
        for i, j in itertools.combinations(range(len(path)), 2):
            if j > i + 1:
                assert not tg.graph.has_edge(path[i], path[j]), (path, path[i], path[j])


@pytest.mark.parametrize("name", sorted(ENTRIES))
@pytest.mark.parametrize("cost", ARC_COSTS)
def test_routes_come_in_nondecreasing_cost(name, cost):
    costs = [r.cost for r in itertools.islice(routes(task_graph(name), cost), 20)]
    assert costs == sorted(costs)
    assert all(c >= 0.0 for c in costs)


def test_route_cost_sums_its_arcs_under_each_criterion():
    tg = task_graph("paper_lab.yaml")
    for cost in ARC_COSTS:
        for route in itertools.islice(routes(tg, cost), 5):
            path = (START, *route.objects, GOAL)
            arcs = [tg.graph.edges[a, b][cost] for a, b in itertools.pairwise(path)]
            assert route.cost == pytest.approx(sum(arcs))


def test_an_object_does_not_touch_a_room_through_a_wall():
    # unsolvable's red_chair_1 stands 0.13 m from the dividing wall, within reach of the
    # other room's floor: touching is measured across open floor only
    tg = task_graph("unsolvable.yaml")
    assert tg.regions["red_chair_1"] == tg.regions[START]
    assert not tg.regions["red_chair_1"] & tg.regions[GOAL]


def test_unknown_cost_lists_the_known_ones():
    with pytest.raises(UnknownCostError, match="distance"):
        next(routes(task_graph("free_walk.yaml"), "speed"))


def test_paper_lab_build_time_is_reported(record_property):
    task_graph.cache_clear()
    task_graph("paper_lab.yaml")
    seconds = BUILD_SECONDS["paper_lab.yaml"]
    record_property("paper_lab_task_graph_build_s", round(seconds, 3))
    assert seconds > 0.0  # measured and reported, never bounded here


@pytest.mark.parametrize("name", ["paper_lab.yaml", "scaling/clutter_30.yaml"])
def test_walking_distances_of_the_arcs_alone_equal_the_dense_ones(name):
    import numpy as np

    from envmanip_tamp.strategies.task_graph_model import _walking_distances
    from envmanip_tamp.world.footprint import Footprint

    scene = load_inputs(DOMAIN, SCENES / name).scene
    fixed = [Footprint.of_shape(f.shape, f.pose) for f in scene.fixed]
    anchors = [(scene.start.x, scene.start.y), *((o.pose.x, o.pose.y) for o in scene.movable),
               (scene.goal.x, scene.goal.y)]
    radius = min(scene.robot.footprint) / 2.0  # the disc the task graph measures walks with
    dense = _walking_distances(fixed, scene.bounds, anchors, radius=radius)
    pairs = {(i, j) for i in range(len(anchors)) for j in range(i + 1, len(anchors)) if (i + j) % 3 == 0}
    sparse = _walking_distances(fixed, scene.bounds, anchors, pairs=pairs, radius=radius)
    for i, j in pairs:
        assert sparse[i, j] == pytest.approx(dense[i, j], abs=1e-9)
        assert sparse[j, i] == pytest.approx(dense[j, i], abs=1e-9)
    # the graph's arc weights are those of the dense distances
    graph = task_graph(name) if name == "paper_lab.yaml" else None
    if graph is not None:
        index = {n: k for k, n in enumerate(graph.nodes)}
        for u, v, data in graph.graph.edges(data=True):
            assert data["walk"] == pytest.approx(dense[index[u], index[v]], abs=1e-9)
    assert np.all(np.isfinite(sparse))
