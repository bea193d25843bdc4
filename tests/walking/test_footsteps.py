"""Footstep planning along base paths: straight, turning, sideways, through a narrow gap
(repair), and a blocked walk (failure value). Every sequence passes the checker."""

from __future__ import annotations

import math

import numpy as np
import pytest

from envmanip_tamp.walking.footstep_check import check_footsteps
from envmanip_tamp.walking.footsteps import FootstepFailure, FootstepPlan, plan_footsteps
from envmanip_tamp.walking.steps import (
    relative_step,
    same_pose,
    sole_footprint,
    sole_pose,
    stance_feet,
    step_violation,
    swing_clear,
)
from envmanip_tamp.world.footprint import separation
from envmanip_tamp.world.shapes import Pose2D
from tests.walking.floors import boxes, free

STRAIGHT = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
TURN = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, math.pi / 2], [1.0, 1.0, math.pi / 2]])
SIDESTEP = np.array([[0.0, 0.0, 0.0], [0.0, 0.5, 0.0]])
# Two low walls 0.292 m apart from x = 0.8 to 1.4: the feet's nominal outer edges are
# 0.15 m either side of the path, so nominal soles hit them; 4 mm inward they fit.
GAP_WALLS = ((0.8, 0.146, 1.4, 0.6), (0.8, -0.6, 1.4, -0.146))
GAP = np.array([[0.0, 0.0, 0.0], [2.2, 0.0, 0.0]])


def planned(path, params, collides=free) -> FootstepPlan:
    plan = plan_footsteps(path, params, collides)
    assert isinstance(plan, FootstepPlan), plan
    assert check_footsteps(plan.footsteps, plan.start, plan.stance, params, collides) is None
    return plan


def steps_relative(plan: FootstepPlan):
    feet = plan.start
    for step in plan.footsteps:
        support = feet.of("right" if step.side == "left" else "left")
        yield relative_step(support, step.pose, step.side)
        feet = feet.moved(step.side, step.pose)


def test_straight_walk_takes_the_longest_steps_and_ends_on_the_stance(params):
    plan = planned(STRAIGHT, params)
    forward = [f for f, _, _ in steps_relative(plan)]
    # 2 m at up to 0.22 m ahead of the support foot: 10 strides and the feet brought together
    assert 10 <= len(plan.footsteps) <= 12
    assert max(forward) == pytest.approx(params.limits.forward, abs=0.011)
    assert plan.stance == stance_feet(Pose2D(2.0, 0.0, 0.0), params)
    last_two = plan.footsteps[-2:]
    assert {s.side for s in last_two} == {"left", "right"}
    assert all(same_pose(s.pose, plan.stance.of(s.side)) for s in last_two)


def test_footsteps_land_one_step_duration_apart(params):
    plan = planned(STRAIGHT, params)
    times = np.array([s.t for s in plan.footsteps])
    assert np.allclose(np.diff(times), params.step_duration)
    assert plan.duration == times[-1]


def test_turn_of_90_degrees_stays_within_the_turn_limits(params):
    plan = planned(TURN, params)
    turns = [t for _, _, t in steps_relative(plan)]
    assert max(turns) <= params.limits.turn_out + 1e-9
    assert -min(turns) <= params.limits.turn_in + 1e-9
    assert plan.footsteps[-1].pose.yaw == pytest.approx(math.pi / 2)
    assert any(abs(t) > 0.1 for t in turns)  # the feet really turn on the spot


def test_sidestep_leads_with_the_foot_on_the_side_it_goes(params):
    plan = planned(SIDESTEP, params)
    assert plan.footsteps[0].side == "left"
    outward = [lat - params.foot_separation for _, lat, _ in steps_relative(plan)]
    assert max(outward) == pytest.approx(params.limits.outward, abs=0.011)
    assert all(abs(f) < 1e-9 for f, _, _ in steps_relative(plan))


def test_narrow_gap_is_passed_by_shifting_the_feet_inward(params):
    collides = boxes(*GAP_WALLS)
    nominal_in_gap = sole_pose(Pose2D(1.1, 0.0, 0.0), "left", params)
    assert collides(sole_footprint(nominal_in_gap, params))  # the nominal placement collides
    plan = planned(GAP, params, collides)
    in_gap = [s for s in plan.footsteps if 0.8 - 0.12 < s.pose.x < 1.4 + 0.12]
    assert in_gap
    assert all(abs(s.pose.y) < params.foot_separation / 2 - 1e-3 for s in in_gap)


def test_blocked_walk_returns_a_failure_value(params):
    wall = boxes((1.0, -1.0, 1.05, 1.0))  # a low wall across the path: no sole can pass it
    result = plan_footsteps(STRAIGHT, params, wall)
    assert isinstance(result, FootstepFailure)
    assert "foot" in result.reason
    assert 0.5 < result.at.x < 1.3  # the base pose where the feet got stuck, before the wall


def test_final_stance_in_collision_is_a_failure(params):
    result = plan_footsteps(STRAIGHT, params, boxes((1.95, 0.05, 2.1, 0.12)))
    assert isinstance(result, FootstepFailure)
    assert "final stance" in result.reason


def test_walk_that_goes_nowhere_has_no_footsteps(params):
    plan = planned(np.array([[0.5, 0.5, 0.3]]), params)
    assert plan.footsteps == ()


def test_walk_starts_from_the_given_feet(params):
    start = stance_feet(Pose2D(0.0, 0.0, 0.0), params).moved(
        "left", sole_pose(Pose2D(0.1, 0.0, 0.0), "left", params))
    plan = plan_footsteps(STRAIGHT, params, free, start)
    assert isinstance(plan, FootstepPlan)
    assert plan.start == start
    assert check_footsteps(plan.footsteps, start, plan.stance, params, free) is None


def test_planning_is_deterministic(params):
    collides = boxes(*GAP_WALLS)
    assert plan_footsteps(GAP, params, collides) == plan_footsteps(GAP, params, collides)


def test_bad_path_is_a_bug_of_the_caller(params):
    with pytest.raises(ValueError):
        plan_footsteps(np.zeros((3, 2)), params, free)


def test_a_swing_turned_through_the_support_foot_is_refused_though_it_lands_clear(params):
    """paper_lab's ankles: the left foot lifted 0.1 m behind the right one and landing 0.2 m ahead, 0.6 rad
    turned out beside it is a step within the limits whose plate clears the other at landing,
    but on the way its inner corner crosses the right foot's plate."""
    support = Pose2D(0.0, 0.0, 0.0)  # the right foot
    lift = Pose2D(-0.1, 0.16, 0.0)
    land = Pose2D(0.2, 0.18, 0.6)
    assert step_violation(support, land, "left", params) is None
    assert separation(sole_footprint(support, params), sole_footprint(land, params)) > 0.0
    assert not swing_clear(lift, land, support, params)
    assert swing_clear(lift, Pose2D(0.1, 0.16, 0.0), support, params)  # straight past it: clear


@pytest.mark.parametrize("path", [STRAIGHT, TURN, SIDESTEP], ids=["straight", "turn", "sidestep"])
def test_planned_swings_keep_clear_of_the_support_foot(params, path):
    plan = planned(path, params)
    feet = plan.start
    for step in plan.footsteps:
        support = feet.of("right" if step.side == "left" else "left")
        lift = feet.of(step.side)
        for k in range(1, 20):
            u = k / 20
            turn = math.remainder(step.pose.yaw - lift.yaw, math.tau)
            pose = Pose2D(lift.x + u * (step.pose.x - lift.x), lift.y + u * (step.pose.y - lift.y), lift.yaw + u * turn)
            assert separation(sole_footprint(support, params), sole_footprint(pose, params)) > 0.0
        feet = feet.moved(step.side, step.pose)
