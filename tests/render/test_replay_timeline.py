"""A plan as the replay's keyframes (issue 12, item 2): every step in order with its PDDL
action, the base along each path, displaced objects along their ``object_path`` (lifted ones
raised by the hands), walking data played as recorded, and joints by name."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from envmanip_tamp.plan.model import DisplaceStep, ReleaseStep, WalkStep
from envmanip_tamp.plan.walking_fields import FootstepRecord, StepWalking, WalkingSummary
from envmanip_tamp.render.replay_scene import replay_of
from envmanip_tamp.world.shapes import wrap_angle


@pytest.fixture(scope="module")
def replay(paper_lab, paper_lab_plan):
    return replay_of(paper_lab, paper_lab_plan)


def test_every_step_plays_once_in_order_with_its_pddl(replay, paper_lab_plan):
    spans = replay.timeline.spans
    assert [(s.index, s.action, s.pddl) for s in spans] == [
        (i, step.action, step.pddl) for i, step in enumerate(paper_lab_plan.steps)]
    assert all(a.end <= b.start for a, b in itertools.pairwise(spans))
    assert all(s.start < s.end for s in spans)
    assert replay.timeline.duration >= spans[-1].end
    assert replay.timeline.span_at(spans[2].start + 0.01) == spans[2]


def test_the_robot_walks_each_path_and_ends_at_the_plans_last_pose(replay, paper_lab_plan):
    timeline = replay.timeline
    walk = next(s for s in timeline.spans if s.action == "walk")
    base, _ = timeline.robot_at(walk.end)
    assert base[:2] == pytest.approx(paper_lab_plan.steps[walk.index].path[-1][:2], abs=1e-9)
    last, _ = timeline.robot_at(timeline.duration)
    final = paper_lab_plan.final_robot_pose()
    assert last[:2] == pytest.approx(final[:2], abs=1e-9)
    assert wrap_angle(last[3] - final[2]) == pytest.approx(0.0, abs=1e-9)


def test_displaced_objects_follow_their_object_path_and_end_where_the_plan_puts_them(replay, paper_lab_plan):
    timeline = replay.timeline
    rest = {s.name: s.pose for s in replay.movable}
    for span in timeline.spans:
        step = paper_lab_plan.steps[span.index]
        if not isinstance(step, DisplaceStep):
            continue
        mid = len(step.object_path) // 2
        x, y, _, _ = timeline.object_at(step.object, span.start, rest[step.object])
        assert (x, y) == pytest.approx(step.from_pose[:2], abs=1e-6)
        end = timeline.object_at(step.object, span.end, rest[step.object])
        assert end[:2] == pytest.approx(step.to_pose[:2], abs=1e-6)
        assert any(np.hypot(k.pose[0] - step.object_path[mid][0], k.pose[1] - step.object_path[mid][1]) < 1e-9
                   for k in timeline.objects[step.object])
    for name, pose in paper_lab_plan.final_object_poses().items():
        x, y, z, _ = timeline.object_at(name, timeline.duration, rest[name])
        assert (x, y, z) == pytest.approx((pose[0], pose[1], 0.0), abs=1e-6)


def test_a_lifted_box_rises_with_the_hands_and_a_pushed_chair_stays_on_the_floor(replay, paper_lab_plan):
    timeline = replay.timeline
    rest = {s.name: s.pose for s in replay.movable}
    heights = {}
    for span in timeline.spans:
        step = paper_lab_plan.steps[span.index]
        if isinstance(step, DisplaceStep):
            heights[step.object] = timeline.object_at(step.object, (span.start + span.end) / 2, rest[step.object])[2]
    assert heights["brown_box_5"] > 0.1  # type box: lift and place
    assert heights["red_chair_2"] == 0.0 and heights["red_chair_3"] == 0.0  # chairs: pushed
    release = next(s for s in timeline.spans if isinstance(paper_lab_plan.steps[s.index], ReleaseStep))
    assert timeline.object_at("brown_box_5", release.end, rest["brown_box_5"])[2] == 0.0


def test_walking_data_plays_its_trajectory_every_dt_and_keeps_its_footsteps(paper_lab, paper_lab_plan):
    walk = paper_lab_plan.steps[0]
    assert isinstance(walk, WalkStep)
    rows, dt = 21, 0.05
    names = paper_lab_plan.joint_names
    knee = names.index("RLEG_JOINT3")
    trajectory = [[0.87 + (0.2 if k == 10 else 0.0) if j == knee else 0.0 for j in range(len(names))]
                  for k in range(rows)]
    (x0, y0, _), (x1, y1, _) = walk.path[0], walk.path[-1]
    com = [(k * dt, x0 + (x1 - x0) * k / (rows - 1), y0 + (y1 - y0) * k / (rows - 1), 0.76) for k in range(rows)]
    walking = StepWalking(dt=dt, footsteps=(FootstepRecord("right", (x0 + 0.2, y0 - 0.08, 0.0), 0.8),
                                            FootstepRecord("left", (x0 + 0.4, y0 + 0.08, 0.0), 1.0)),
                          zmp=[row[:3] for row in com], com=com)
    walked = dataclasses.replace(walk, trajectory=trajectory, walking=walking)
    plan = dataclasses.replace(paper_lab_plan, steps=(walked,), displaced=(),
                               walking=WalkingSummary(sole=(0.22, 0.14), dt=dt, com_height=0.76))
    timeline = replay_of(paper_lab, plan).timeline
    span = timeline.spans[0]
    assert span.end - span.start == pytest.approx((rows - 1) * dt)
    _, joints = timeline.robot_at(span.start + 10 * dt)
    robot_names = replay_of(paper_lab).robot.joint_names
    assert joints[robot_names.index("RLEG_JOINT3")] == pytest.approx(1.07)
    assert [(f.side, f.t) for f in timeline.footsteps] == [("right", pytest.approx(span.start + 0.8)),
                                                          ("left", pytest.approx(span.start + 1.0))]


def test_a_plan_naming_some_joints_moves_those_and_keeps_the_others_nominal(paper_lab, paper_lab_plan):
    grasp_index = next(i for i, s in enumerate(paper_lab_plan.steps) if s.action == "grasp")
    grasp = paper_lab_plan.steps[grasp_index]
    names = ("RARM_JOINT0", "LARM_JOINT0")
    rows = [[0.0, 0.0], [-0.6, -0.6]]
    plan = dataclasses.replace(paper_lab_plan, joint_names=names, displaced=(),
                               steps=(dataclasses.replace(grasp, trajectory=rows),))
    replay = replay_of(paper_lab, plan)
    _, joints = replay.timeline.robot_at(replay.timeline.duration)
    nominal = replay.robot.nominal()
    order = replay.robot.joint_names
    moved = {order.index(n) for n in names}
    assert [joints[i] for i in sorted(moved)] == pytest.approx([-0.6, -0.6])
    assert all(joints[i] == pytest.approx(nominal[i]) for i in range(len(order)) if i not in moved)
