"""The plan file: byte-stable writing, round trips, and every rejection of `read_plan`."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp.errors import InputError
from envmanip_tamp.plan import (
    DisplaceStep,
    GraspStep,
    Metrics,
    Plan,
    ReleaseStep,
    WalkStep,
    plan_to_json,
    read_plan,
    write_plan,
)
from envmanip_tamp.plan.reader import plan_from_json

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures" / "plans"
SOLVED = FIXTURES / "doorway_solved.json"


def fixture_data() -> dict:
    return json.loads(SOLVED.read_text())


def problems_of(data: dict | str, tmp_path: Path) -> list[str]:
    path = tmp_path / "plan.json"
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    with pytest.raises(InputError) as info:
        read_plan(path)
    return [str(p) for p in info.value.problems]


def small_plan(**changes) -> Plan:
    fields = {
        "status": "solved",
        "scene": "doorway",
        "domain": "envmanip",
        "strategy": "task-graph",
        "cost": "distance",
        "seed": 3,
        "displaced": ("red_chair_1",),
        "metrics": Metrics(
            cost=2.0,
            walk_distance=2.0,
            workload=3.0,
            planning_time_s=0.25,
            sampler_calls={"stance": 1, "path": 4},
        ),
        "joint_names": ("J0", "J1"),
        "steps": (
            WalkStep("(walk q0 q1)", [(0.8, 2.0, 0.0), (2.35, 2.0, 0.0)]),
            GraspStep("(grasp red_chair_1)", "red_chair_1", (2.35, 2.0, 0.0), [(0.0, 0.0), (0.1, -0.1)]),
            DisplaceStep(
                "(displace red_chair_1)",
                "red_chair_1",
                (3.0, 2.0, 0.0),
                (3.4, 2.0, 0.0),
                [(2.35, 2.0, 0.0), (2.75, 2.0, 0.0)],
                [(3.0, 2.0, 0.0), (3.4, 2.0, 0.0)],
                [(0.1, -0.1)],
            ),
            ReleaseStep("(release red_chair_1)", "red_chair_1", [(0.1, -0.1), (0.0, 0.0)]),
        ),
    }
    fields.update(changes)
    return Plan(**fields)


# --- writing and round trips -------------------------------------------------------------


def test_fixture_reads_and_writes_back_byte_for_byte():
    text = SOLVED.read_text()
    plan = read_plan(SOLVED)
    assert plan.solved and plan.displaced == ("red_chair_1", "blue_trash_box_1")
    assert [s.action for s in plan.steps] == ["walk", "grasp", "displace", "release"] * 2 + ["walk"]
    assert plan_to_json(plan) == text


def test_write_then_read_gives_the_same_plan(tmp_path):
    plan = small_plan()
    write_plan(plan, tmp_path / "p.json")
    assert read_plan(tmp_path / "p.json") == plan
    assert list(tmp_path.iterdir()) == [tmp_path / "p.json"]


def test_same_plan_same_bytes_and_keys_in_contract_order():
    a, b = plan_to_json(small_plan()), plan_to_json(small_plan())
    assert a == b and a.endswith("\n")
    keys = list(json.loads(a))
    assert keys == [
        "format",
        "status",
        "reason",
        "scene",
        "domain",
        "strategy",
        "cost",
        "seed",
        "displaced",
        "metrics",
        "joint_names",
        "steps",
    ]
    step = json.loads(a)["steps"][2]
    assert list(step) == ["action", "pddl", "object", "from", "to", "path", "object_path", "trajectory"]


def test_floats_are_rounded_to_six_decimals_and_minus_zero_is_zero():
    plan = small_plan(steps=(WalkStep("(walk)", [(0.1 + 0.2, -0.0, 1.23456789)]),), displaced=())
    data = json.loads(plan_to_json(plan))
    assert data["steps"][0]["path"] == [[0.3, 0.0, 1.234568]]
    assert '"path": [\n' in plan_to_json(plan) and "-0.0" not in plan_to_json(plan)


def test_only_timings_differ_between_runs():
    fast = plan_to_json(
        small_plan(metrics=Metrics(cost=2.0, walk_distance=2.0, workload=3.0, planning_time_s=0.1))
    )
    slow = plan_to_json(
        small_plan(metrics=Metrics(cost=2.0, walk_distance=2.0, workload=3.0, planning_time_s=9.0))
    )
    diff = [(x, y) for x, y in zip(fast.splitlines(), slow.splitlines(), strict=True) if x != y]
    assert len(diff) == 1 and "planning_time_s" in diff[0][0]


def test_numpy_input_becomes_plain_floats():
    path = np.array([[0.0, 0.0, 0.0], [1.0, np.float32(2.5), 0.5]])
    traj = np.zeros((3, 2))
    step = GraspStep("(grasp a)", "a", np.array([1.0, 2.0, 0.0]), traj)
    walk = WalkStep("(walk)", path)
    for value in (*walk.path, step.stance, *step.trajectory):
        assert isinstance(value, tuple) and all(type(v) is float for v in value)
    assert isinstance(walk.path, tuple)


def test_sampler_calls_are_read_only_and_sorted():
    m = Metrics(planning_time_s=1.0, sampler_calls={"stance": 2, "ik": np.int64(5)})
    assert list(m.sampler_calls) == ["ik", "stance"] and type(m.sampler_calls["ik"]) is int
    with pytest.raises(TypeError):
        m.sampler_calls["ik"] = 3  # type: ignore[index]
    assert hash(m) == hash(Metrics(planning_time_s=1.0, sampler_calls={"ik": 5, "stance": 2}))


def test_unsolved_plans_have_no_steps_key_and_read_back(tmp_path):
    for status in ("unsolvable", "failed", "timeout"):
        plan = Plan(
            status=status,
            reason="start and goal are disconnected with every object removed",
            scene="doorway",
            domain="envmanip",
            strategy="backtrack",
            cost="workload",
            seed=0,
            metrics=Metrics(planning_time_s=0.5, sampler_calls={"path": 1}),
        )
        text = plan_to_json(plan)
        data = json.loads(text)
        assert "steps" not in data and data["metrics"]["cost"] is None and data["displaced"] == []
        write_plan(plan, tmp_path / f"{status}.json")
        assert read_plan(tmp_path / f"{status}.json") == plan


def test_a_failed_plan_file_reads_back_and_needs_a_reason_and_no_steps(tmp_path):
    plan = Plan(status="failed", reason="gave up: no skeleton binds within 6 sampler calls per instance",
                scene="doorway", domain="envmanip", strategy="backtrack", cost="distance", seed=0,
                metrics=Metrics(planning_time_s=3.5, sampler_calls={"path": 9}))
    write_plan(plan, tmp_path / "failed.json")
    again = read_plan(tmp_path / "failed.json")
    assert again == plan and again.status == "failed" and not again.solved
    assert json.loads((tmp_path / "failed.json").read_text())["status"] == "failed"
    data = json.loads(plan_to_json(plan))
    data["reason"] = None
    assert problems_of(data, tmp_path) == [
        (f"{tmp_path / 'plan.json'}: reason: a failed plan needs a reason, found None "
        "(expected a non-empty string saying why there is no plan)")
    ]
    data = fixture_data()
    data.update(status="failed", reason="gave up")
    assert any("steps: a failed plan has no steps" in p for p in problems_of(data, tmp_path))
    with pytest.raises(ValueError):
        small_plan(status="failed", reason="gave up")  # steps in a failed plan
    with pytest.raises(ValueError):
        small_plan(status="failed", reason=None, steps=(), displaced=())


def test_walk_efficiency_metrics_round_trip_and_older_plans_load_without_them(tmp_path):
    metrics = Metrics(cost=2.0, walk_distance=2.0, workload=3.0, planning_time_s=0.25,
                      sampler_calls={"stance": 1, "path": 4}, walk_bound=1.6, walk_efficiency=1.25,
                      walk_efficiency_max=1.5)
    plan = small_plan(metrics=metrics)
    write_plan(plan, tmp_path / "p.json")
    again = read_plan(tmp_path / "p.json")
    assert again == plan and hash(again.metrics) == hash(metrics)
    written = json.loads((tmp_path / "p.json").read_text())["metrics"]
    assert [written[k] for k in ("walk_bound", "walk_efficiency", "walk_efficiency_max")] == [1.6, 1.25, 1.5]
    # the bound recorded as 0 (no walking): the ratios are null, written so and read back
    still = small_plan(metrics=Metrics(cost=2.0, walk_distance=2.0, workload=3.0, walk_bound=0.0))
    data = json.loads(plan_to_json(still))["metrics"]
    assert data["walk_bound"] == 0.0
    assert data["walk_efficiency"] is None and data["walk_efficiency_max"] is None
    assert plan_from_json(plan_to_json(still)) == still
    # a plan written before the walk efficiency existed: no keys, None, written back unchanged
    old = read_plan(SOLVED)
    m = old.metrics
    assert (m.walk_bound, m.walk_efficiency, m.walk_efficiency_max) == (None, None, None)
    assert "walk_efficiency" not in plan_to_json(old)


def test_unsolved_plan_with_empty_steps_list_is_accepted(tmp_path):
    data = {
        "format": "envmanip-plan/1",
        "status": "timeout",
        "reason": "time limit 60 s",
        "scene": "s",
        "domain": "d",
        "strategy": "task-graph",
        "cost": "distance",
        "seed": 1,
        "displaced": [],
        "metrics": {
            "cost": None,
            "walk_distance": None,
            "workload": None,
            "planning_time_s": 60.0,
            "sampler_calls": {},
        },
        "joint_names": [],
        "steps": [],
    }
    (tmp_path / "p.json").write_text(json.dumps(data))
    assert read_plan(tmp_path / "p.json").steps == ()


def test_plan_helpers():
    plan = read_plan(SOLVED)
    assert plan.final_object_poses() == {
        "red_chair_1": (4.0, 2.95, 0.0),
        "blue_trash_box_1": (4.4, 0.75, 0.0),
    }
    assert plan.final_robot_pose() == (5.3, 2.0, 0.0)
    assert plan.base_path()[0] == (0.8, 2.0, 0.0)
    assert [s.object for s in plan.displace_steps()] == list(plan.displaced)


# --- the model refuses wrong values (bugs of whoever builds a plan) ---------------------


@pytest.mark.parametrize(
    "build",
    [
        lambda: WalkStep("(walk)", [(0.0, 0.0)]),
        lambda: WalkStep("(walk)", [(0.0, math.nan, 0.0)]),
        lambda: WalkStep("(walk)", []),
        lambda: GraspStep("(grasp)", "", (0.0, 0.0, 0.0), []),
        lambda: ReleaseStep("(release)", "a", [(0.0, 1.0), (0.0,)]),
        lambda: small_plan(status="done"),
        lambda: small_plan(format="envmanip-plan/2"),
        lambda: small_plan(reason="why"),
        lambda: small_plan(status="timeout", reason="time"),  # steps in a timeout plan
        lambda: small_plan(status="timeout", reason=None, steps=(), displaced=()),
        lambda: small_plan(displaced=()),
        lambda: small_plan(joint_names=("J0",)),
        lambda: small_plan(seed=1.5),
        lambda: Metrics(planning_time_s=-1.0),
        lambda: Metrics(cost=math.inf),
        lambda: Metrics(sampler_calls={"ik": -1}),
        lambda: Metrics(walk_bound=-1.0),
        lambda: Metrics(walk_efficiency=0.0),
        lambda: Metrics(walk_efficiency_max=math.nan),
    ],
)
def test_model_rejects_wrong_values(build):
    with pytest.raises(ValueError):
        build()


def test_model_is_frozen():
    plan = small_plan()
    with pytest.raises(AttributeError):
        plan.status = "timeout"  # type: ignore[misc]
    with pytest.raises(AttributeError):
        plan.steps[0].path = ()  # type: ignore[misc]


# --- read_plan rejections ------------------------------------------------------------------


def _set(path: list, value):
    def mutate(data):
        target = data
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value

    return mutate


def _delete(path: list):
    def mutate(data):
        target = data
        for key in path[:-1]:
            target = target[key]
        del target[path[-1]]

    return mutate


def _unsolvable_with_steps(data):
    data["status"] = "unsolvable"
    data["reason"] = "no path"


def _unsolvable_displacing(data):
    data["status"] = "unsolvable"
    data["reason"] = "no path"
    del data["steps"]


REJECTIONS = [
    # (what is changed, mutation, text the problem must contain: the field and the complaint)
    ("format", _set(["format"], "envmanip-plan/9"), "format: unknown format 'envmanip-plan/9'"),
    ("format missing", _delete(["format"]), "missing field 'format'"),
    ("status", _set(["status"], "done"), "status: unknown value 'done' (expected one of solved, unsolvable"),
    ("status missing", _delete(["status"]), "missing field 'status'"),
    ("reason in solved", _set(["reason"], "because"), "reason: a solved plan has no reason"),
    ("reason missing", _delete(["reason"]), "missing field 'reason'"),
    ("steps in unsolvable", _unsolvable_with_steps, "steps: a unsolvable plan has no steps"),
    ("displaced in unsolvable", _unsolvable_displacing, "displaced: a unsolvable plan displaces nothing"),
    ("scene", _set(["scene"], "bad name!"), "scene: invalid name 'bad name!'"),
    ("scene missing", _delete(["scene"]), "missing field 'scene'"),
    ("domain", _set(["domain"], 3), "domain: not a string"),
    ("strategy", _set(["strategy"], ""), "strategy: empty string"),
    ("cost", _set(["cost"], None), "cost: not a string"),
    ("seed float", _set(["seed"], 1.5), "seed: not an integer"),
    ("seed bool", _set(["seed"], True), "seed: not an integer"),
    ("seed missing", _delete(["seed"]), "missing field 'seed'"),
    ("unknown key", _set(["colour"], "red"), "colour: unknown field"),
    (
        "displaced order",
        _set(["displaced"], ["blue_trash_box_1", "red_chair_1"]),
        "displaced: ['blue_trash_box_1'",
    ),
    ("displaced entry", _set(["displaced", 0], 7), "displaced[0]: invalid entry 7"),
    ("displaced type", _set(["displaced"], "red_chair_1"), "displaced: not a list"),
    ("metrics type", _set(["metrics"], []), "metrics: not a mapping"),
    (
        "metrics missing key",
        _delete(["metrics", "planning_time_s"]),
        "metrics: missing field 'planning_time_s'",
    ),
    ("metrics null cost", _set(["metrics", "cost"], None), "metrics.cost: null in a solved plan"),
    (
        "metrics negative",
        _set(["metrics", "walk_distance"], -1.0),
        "metrics.walk_distance: must be at least 0",
    ),
    ("metrics string", _set(["metrics", "workload"], "4.5"), "metrics.workload: not a number"),
    ("metrics unknown", _set(["metrics", "energy"], 1.0), "metrics.energy: unknown field"),
    ("walk bound", _set(["metrics", "walk_bound"], -0.5), "metrics.walk_bound: must be at least 0"),
    ("walk efficiency", _set(["metrics", "walk_efficiency"], 0.0),
     "metrics.walk_efficiency: must be positive"),
    ("worst walk", _set(["metrics", "walk_efficiency_max"], "1.2"),
     "metrics.walk_efficiency_max: not a number"),
    (
        "sampler calls",
        _set(["metrics", "sampler_calls", "path"], 1.5),
        "metrics.sampler_calls.path: not a count",
    ),
    ("sampler calls type", _set(["metrics", "sampler_calls"], [1]), "metrics.sampler_calls: not a mapping"),
    ("joint names duplicate", _set(["joint_names", 1], "RARM_JOINT0"), "joint_names: duplicate entries"),
    ("joint names entry", _set(["joint_names", 0], ""), "joint_names[0]: invalid entry"),
    ("steps type", _set(["steps"], {}), "steps: not a list"),
    ("steps missing", _delete(["steps"]), "missing field 'steps'"),
    ("step type", _set(["steps", 0], [1, 2]), "steps[0]: must be a mapping"),
    ("step action", _set(["steps", 0, "action"], "jump"), "steps[0].action: unknown value 'jump'"),
    ("step action missing", _delete(["steps", 0, "action"]), "steps[0]: missing field 'action'"),
    ("step unknown key", _set(["steps", 0, "speed"], 1.0), "steps[0] (walk).speed: unknown field"),
    ("walk pddl", _set(["steps", 0, "pddl"], ""), "steps[0] (walk).pddl: empty string"),
    ("walk path missing", _delete(["steps", 0, "path"]), "steps[0] (walk): missing field 'path'"),
    ("walk path empty", _set(["steps", 0, "path"], []), "steps[0] (walk).path: empty path"),
    ("walk path type", _set(["steps", 0, "path"], None), "steps[0] (walk).path: not a list"),
    (
        "waypoint length",
        _set(["steps", 0, "path", 1], [2.35, 2.0]),
        "steps[0] (walk).path[1]: wrong length 2",
    ),
    ("waypoint number", _set(["steps", 0, "path", 0, 1], "2"), "steps[0] (walk).path[0]: not a number"),
    ("waypoint bool", _set(["steps", 0, "path", 0, 1], False), "steps[0] (walk).path[0]: not a number"),
    (
        "waypoint nan",
        _set(["steps", 0, "path", 0, 0], math.nan),
        "steps[0] (walk).path[0]: non-finite number",
    ),
    (
        "waypoint inf",
        _set(["steps", 8, "path", 2, 2], math.inf),
        "steps[8] (walk).path[2]: non-finite number",
    ),
    (
        "grasp object",
        _set(["steps", 1, "object"], "9lives"),
        "steps[1] (grasp).object: invalid name '9lives'",
    ),
    ("grasp stance", _delete(["steps", 1, "stance"]), "steps[1] (grasp): missing field 'stance'"),
    (
        "grasp stance length",
        _set(["steps", 1, "stance"], [1, 2, 3, 4]),
        "steps[1] (grasp).stance: wrong length 4",
    ),
    (
        "grasp joints",
        _set(["steps", 1, "trajectory", 2], [0.0, 0.0, 0.0]),
        "steps[1] (grasp).trajectory[2]: wrong length 3 (expected a joint vector of 4 finite numbers",
    ),
    (
        "grasp trajectory type",
        _set(["steps", 1, "trajectory"], "none"),
        "steps[1] (grasp).trajectory: not a list",
    ),
    ("displace from", _set(["steps", 2, "from"], [3.0, 2.0]), "steps[2] (displace).from: wrong length 2"),
    ("displace to", _delete(["steps", 2, "to"]), "steps[2] (displace): missing field 'to'"),
    (
        "displace object path end",
        _set(["steps", 2, "object_path", 2], [4.0, 3.0, 0.0]),
        "steps[2] (displace).object_path: ends at [4.0, 3.0, 0.0], not at 'to'",
    ),
    (
        "displace object path start",
        _set(["steps", 2, "from"], [3.1, 2.0, 0.0]),
        "steps[2] (displace).object_path: begins at [3.0, 2.0, 0.0], not at 'from'",
    ),
    (
        "displace robot path",
        _set(["steps", 2, "path", 0], [1.0]),
        "steps[2] (displace).path[0]: wrong length 1",
    ),
    (
        "displace trajectory",
        _set(["steps", 2, "trajectory", 0, 3], None),
        "steps[2] (displace).trajectory[0]",
    ),
    ("release object", _delete(["steps", 3, "object"]), "steps[3] (release): missing field 'object'"),
    ("release stance", _set(["steps", 3, "stance"], [0, 0, 0]), "steps[3] (release).stance: unknown field"),
]


@pytest.mark.parametrize("change, mutate, expected", REJECTIONS, ids=[r[0] for r in REJECTIONS])
def test_read_plan_rejects(change, mutate, expected, tmp_path):
    data = fixture_data()
    mutate(data)
    problems = problems_of(data, tmp_path)
    assert any(expected in p for p in problems), problems
    assert all(p.startswith(str(tmp_path / "plan.json") + ": ") for p in problems)


def test_every_problem_is_reported_at_once(tmp_path):
    data = fixture_data()
    data["seed"] = "zero"
    data["steps"][0]["path"] = []
    data["steps"][2]["to"] = "there"
    problems = problems_of(data, tmp_path)
    assert len(problems) == 3, problems


def test_a_missing_field_is_reported_once(tmp_path):
    data = fixture_data()
    del data["scene"]
    del data["steps"][1]["stance"]
    problems = problems_of(data, tmp_path)
    assert sum("'scene'" in p for p in problems) == 1
    assert sum("'stance'" in p for p in problems) == 1


def test_another_format_is_reported_alone(tmp_path):
    problems = problems_of({"format": "other/1", "status": 3}, tmp_path)
    assert len(problems) == 1 and "format" in problems[0]


def test_json_syntax_error_names_the_line(tmp_path):
    text = SOLVED.read_text().replace('"seed": 0,', '"seed": 0', 1)
    line = next(i for i, s in enumerate(text.splitlines(), 1) if '"displaced"' in s)
    problems = problems_of(text, tmp_path)
    assert problems == [
        (f"{tmp_path / 'plan.json'}:{line}: JSON syntax error: Expecting ',' delimiter (column 3) "
        "(expected a JSON plan file)")
    ]


def test_duplicate_keys_are_rejected(tmp_path):
    text = SOLVED.read_text().replace('"seed": 0,', '"seed": 0, "seed": 1,', 1)
    assert any("duplicate key 'seed'" in p for p in problems_of(text, tmp_path))


def test_not_a_mapping(tmp_path):
    assert any("must be a mapping" in p for p in problems_of([1, 2], tmp_path))


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        read_plan(tmp_path / "nope.json")
    (tmp_path / "latin1.json").write_bytes(b"\xff\xfe{")
    with pytest.raises(InputError, match="cannot read file"):
        read_plan(tmp_path / "latin1.json")


def test_plan_from_json_names_its_source():
    with pytest.raises(InputError) as info:
        plan_from_json("{", source="stdin")
    assert str(info.value).startswith("stdin:1: JSON syntax error")
