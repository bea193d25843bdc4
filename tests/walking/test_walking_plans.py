"""Plans with walking patterns (issue 11, `docs/contract.md` section 3b), end to end: a real
solve of a short walk with a turn, its walking fields, the plan file round trip, and each
corruption of its footsteps, ZMP, CoM and joint trajectory rejected by the check that names it."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.plan.model import Plan, WalkStep
from envmanip_tamp.plan.reader import plan_from_json
from envmanip_tamp.plan.walking_fields import FootstepRecord
from envmanip_tamp.plan.writer import plan_to_json
from envmanip_tamp.planner import solve
from envmanip_tamp.validation import validate_plan
from envmanip_tamp.walking.zmp import ZMP_MARGIN

ROOT = Path(__file__).resolve().parents[2]
DOMAIN = ROOT / "domains" / "envmanip.pddl"
SCENE = ROOT / "tests" / "fixtures" / "scenes" / "walk_turn.yaml"


@pytest.fixture(scope="module")
def solved():
    inputs = load_inputs(DOMAIN, SCENE)
    plan = solve(inputs, strategy="task-graph", cost="distance", seed=0, time_limit_s=120.0, walking="pattern")
    assert plan.status == "solved", plan.reason
    assert plan.walking is not None, "the short walk got no walking pattern"
    return inputs.scene, plan


def walk(plan: Plan) -> WalkStep:
    return next(s for s in plan.steps if isinstance(s, WalkStep))


def with_walk(plan: Plan, **changes) -> Plan:
    steps = tuple(replace(s, **changes) if isinstance(s, WalkStep) else s for s in plan.steps)
    return replace(plan, steps=steps)


def with_walking(plan: Plan, **changes) -> Plan:
    return with_walk(plan, walking=replace(walk(plan).walking, **changes))


def test_a_walking_plan_has_footsteps_zmp_com_and_one_joint_vector_every_dt(solved):
    _, plan = solved
    step = walk(plan)
    w = step.walking
    assert plan.walking.sole == (0.22, 0.14) and plan.walking.dt == w.dt == 0.05
    assert len(w.footsteps) >= 6 and {f.side for f in w.footsteps} == {"left", "right"}
    assert all(b.side != a.side and b.t > a.t for a, b in zip(w.footsteps, w.footsteps[1:], strict=False))
    assert len(w.zmp) == len(w.com) == len(step.trajectory)
    times = np.array([row[0] for row in w.com])
    assert np.allclose(np.diff(times), w.dt)
    assert plan.metrics.footsteps == len(w.footsteps)
    assert plan.metrics.execution_time_s >= w.duration


def test_the_walking_plan_is_valid_and_ends_on_the_stance(solved):
    scene, plan = solved
    assert validate_plan(plan, scene) is None


def test_the_plan_file_round_trip_keeps_the_walking_fields(solved):
    _, plan = solved
    text = plan_to_json(plan)
    again = plan_from_json(text)
    assert plan_to_json(again) == text
    assert again.walking == plan.walking
    assert walk(again).walking.footsteps == tuple(
        FootstepRecord(f.side, tuple(round(v, 6) for v in f.pose), round(f.t, 6)) for f in walk(plan).walking.footsteps)


def test_a_plan_file_with_half_its_walking_fields_is_rejected_by_field(solved):
    _, plan = solved
    import json

    data = json.loads(plan_to_json(plan))
    del data["steps"][0]["zmp"]
    with pytest.raises(Exception, match="zmp"):
        plan_from_json(json.dumps(data))


def _moved_footstep(plan: Plan, k: int, dx: float, dy: float) -> Plan:
    steps = list(walk(plan).walking.footsteps)
    f = steps[k]
    steps[k] = FootstepRecord(f.side, (f.pose[0] + dx, f.pose[1] + dy, f.pose[2]), f.t)
    return with_walking(plan, footsteps=tuple(steps))


MUTATIONS = {
    "a footstep beyond the step limits": (lambda p: _moved_footstep(p, 2, 0.0, 0.25), "footsteps"),
    "a footstep off the floor": (lambda p: _moved_footstep(p, 1, -3.0, 0.0), "footsteps"),
    "two footsteps swapped in time": (
        lambda p: with_walking(p, footsteps=(walk(p).walking.footsteps[1], walk(p).walking.footsteps[0],
                                             *walk(p).walking.footsteps[2:])), "footsteps"),
    "a ZMP row outside the soles": (
        lambda p: with_walking(p, zmp=tuple((r[0], r[1] + (0.3 if k == 120 else 0.0), r[2])
                                            for k, r in enumerate(walk(p).walking.zmp))), "zmp"),
    "a CoM row 3 cm off the trajectory": (
        lambda p: with_walking(p, com=tuple((r[0], r[1] + (0.03 if k == 150 else 0.0), *r[2:])
                                            for k, r in enumerate(walk(p).walking.com))), "com_tracking"),
    "a period other than the plan's": (lambda p: with_walking(p, dt=0.04), "walking_fields"),
    "rows that skip a period": (
        lambda p: with_walking(p, com=tuple((r[0] + (0.01 if k == 9 else 0.0), *r[1:])
                                            for k, r in enumerate(walk(p).walking.com))), "walking_fields"),
}


@pytest.mark.parametrize("name", sorted(MUTATIONS))
def test_each_corrupted_walking_field_is_rejected_by_its_check(solved, name):
    scene, plan = solved
    mutate, check = MUTATIONS[name]
    violation = validate_plan(mutate(plan), scene)
    assert violation is not None and violation.check == check, (name, violation)


def test_a_trajectory_whose_left_leg_slips_in_double_support_is_rejected(solved):
    scene, plan = solved
    step = walk(plan)
    q = np.array(step.trajectory)
    k = 60  # standing on both feet before the first step
    hip = list(plan.joint_names).index("LLEG_JOINT2")
    q[k:k + 2, hip] += 0.05
    violation = validate_plan(with_walk(plan, trajectory=tuple(map(tuple, q))), scene)
    assert violation is not None and violation.check in ("sole_tracking", "com_tracking"), violation


def test_a_joint_jump_inside_the_walking_trajectory_is_rejected(solved):
    scene, plan = solved
    q = np.array(walk(plan).trajectory)
    q[200, list(plan.joint_names).index("HEAD_JOINT0")] += 0.15  # barely moves the CoM
    violation = validate_plan(with_walk(plan, trajectory=tuple(map(tuple, q))), scene)
    assert violation is not None and violation.check == "joint_continuity", violation


def test_the_zmp_rows_keep_the_margin_while_walking(solved):
    _, plan = solved
    from envmanip_tamp.validation.walking import _timeline
    from envmanip_tamp.walking.steps import Footstep, stance_feet
    from envmanip_tamp.walking.zmp import zmp_margin
    from envmanip_tamp.world.se2 import Pose2D

    step = walk(plan)
    params = load_inputs(DOMAIN, SCENE).scene.robot.walking
    footsteps = [Footstep(f.side, Pose2D(*f.pose), f.t) for f in step.walking.footsteps]
    phases = _timeline(footsteps, stance_feet(Pose2D(*step.path[0]), params), params, step.walking.duration,
                       step.walking.dt)
    assert zmp_margin(np.array(step.walking.zmp), phases, params).margin >= ZMP_MARGIN - 1e-6


def test_cost_time_without_walking_patterns_is_refused_with_exit_2(tmp_path):
    out = tmp_path / "plan.json"
    run = subprocess.run([sys.executable, "-m", "envmanip_tamp", "solve", str(DOMAIN), str(SCENE), "--cost", "time",
                          "--walking", "none", "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("error:") == 1 and "--walking pattern" in run.stderr
    assert not out.exists()


@pytest.mark.slow
def test_validate_physics_replays_the_walk_upright(solved, tmp_path):
    from envmanip_tamp.plan.writer import write_plan

    _, plan = solved
    path = tmp_path / "plan.json"
    write_plan(plan, path)
    run = subprocess.run([sys.executable, "-m", "envmanip_tamp", "validate", str(DOMAIN), str(SCENE), str(path),
                          "--physics"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "physics: step 0 (walk" in run.stdout and "upright" in run.stdout


def test_the_top_down_picture_draws_every_footstep_in_its_foot_colour(solved):
    from matplotlib.colors import to_rgba

    from envmanip_tamp.render.drawing import FOOT_COLOURS
    from envmanip_tamp.render.top_view import top_down_figure

    scene, plan = solved
    figure = top_down_figure(scene, plan=plan)
    edges = [p.get_edgecolor() for ax in figure.axes for p in ax.patches]
    counts = {side: sum(1 for e in edges if np.allclose(e, to_rgba(colour))) for side, colour in FOOT_COLOURS.items()}
    footsteps = walk(plan).walking.footsteps
    assert counts == {side: sum(1 for f in footsteps if f.side == side) for side in FOOT_COLOURS}


def test_cost_time_plans_with_walking_patterns_and_reports_the_execution_time():
    inputs = load_inputs(DOMAIN, SCENE)
    plan = solve(inputs, strategy="task-graph", cost="time", seed=0, time_limit_s=120.0)
    assert plan.status == "solved" and plan.walking is not None
    assert plan.metrics.cost == pytest.approx(plan.metrics.execution_time_s)


def test_the_html_replay_of_a_walking_plan_plays_its_trajectory_and_draws_its_footsteps(solved, tmp_path):
    from envmanip_tamp.render.html_replay import render_html
    from envmanip_tamp.render.replay_scene import replay_of

    scene, plan = solved
    timeline = replay_of(scene, plan).timeline
    step = walk(plan)
    assert len(timeline.footsteps) == len(step.walking.footsteps)
    assert len(timeline.robot) >= len(step.trajectory)  # one key per walking sample at least
    out = tmp_path / "walk.html"
    render_html(scene, out, plan=plan)
    assert out.stat().st_size > 0


def test_a_validation_past_its_deadline_says_nothing_of_the_plan(solved):
    import time

    from envmanip_tamp.validation import ValidationTimeout

    scene, plan = solved
    with pytest.raises(ValidationTimeout):
        validate_plan(plan, scene, deadline=time.perf_counter() - 1.0)
    assert validate_plan(plan, scene, deadline=time.perf_counter() + 600.0) is None


def test_walking_patterns_not_validated_in_time_leave_the_plan_on_its_validated_base_paths(monkeypatch, caplog):
    """The walking plan's validation (seconds for long walks) runs against the run's deadline;
    when it cannot finish, the plan found is reported on its base paths, which the search
    validated, never with walking patterns nobody checked."""
    from envmanip_tamp import validation

    real = validation.validate_plan
    asked: list[bool] = []

    def out_of_time(plan, scene, *, robot=None, deadline=None):
        asked.append(plan.walking is not None)
        if plan.walking is not None:
            assert deadline is not None  # the walking plan is validated against the deadline
            raise validation.ValidationTimeout("the validation did not finish by its deadline")
        return real(plan, scene, robot=robot, deadline=deadline)

    monkeypatch.setattr(validation, "validate_plan", out_of_time)
    inputs = load_inputs(DOMAIN, SCENE)
    with caplog.at_level("WARNING", logger="envmanip_tamp.planner"):
        plan = solve(inputs, strategy="task-graph", cost="distance", seed=0, time_limit_s=120.0, walking="pattern")
    assert plan.status == "solved" and plan.walking is None
    assert True in asked
    assert all(getattr(s, "walking", None) is None for s in plan.steps)
    assert "ran out validating its walking patterns" in caplog.text
    assert real(plan, inputs.scene) is None
