"""Joint-space RRT-Connect on small boxes of R^d with known free space."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from envmanip_tamp.backends.ompl_joint_planning import interpolate_joints, plan_joint_path

LOWER, UPPER = -np.ones(3), np.ones(3)


def outside_ball(x: np.ndarray) -> np.bool_:
    """Free outside a ball of radius 0.4 at the origin (a numpy bool, as callers return)."""
    return np.linalg.norm(x) > 0.4


def test_interpolation_steps_are_bounded_in_every_coordinate():
    a, b = np.array([0.0, 0.0, 1.0]), np.array([0.35, -0.1, 1.0])
    states = interpolate_joints(a, b, 0.1)
    assert len(states) == 4                                  # ceil(0.35 / 0.1)
    np.testing.assert_array_equal(states[-1], b)
    steps = np.abs(np.diff(np.vstack([a, states]), axis=0))
    assert steps.max() <= 0.1 and steps[:, 2].max() == 0.0
    assert len(interpolate_joints(a, a, 0.1)) == 1
    assert len(interpolate_joints(a, a + 0.2, 0.1)) == 2     # exact multiples add no state
    with pytest.raises(ValueError):
        interpolate_joints(a, b, 0.0)


def test_path_around_a_ball_is_valid_state_by_state():
    start, goal = np.array([-0.8, 0.0, 0.0]), np.array([0.8, 0.0, 0.0])
    plan = plan_joint_path(outside_ball, start, goal, LOWER, UPPER, max_step=0.05)
    assert plan.exact and plan.status == "exact"
    for path in (plan.path, plan.raw_path):
        np.testing.assert_array_equal(path[0], start)
        np.testing.assert_array_equal(path[-1], goal)
        assert np.all(path >= LOWER) and np.all(path <= UPPER)
        dense = np.vstack([path[:1]] + [interpolate_joints(a, b, 0.05) for a, b in itertools.pairwise(path)])
        assert all(outside_ball(x) for x in dense)
    length = lambda p: np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
    assert length(plan.path) <= length(plan.raw_path) + 1e-9
    assert plan.checks > 0 and plan.plan_time_s >= 0.0


def test_straight_free_problem_is_solved():
    plan = plan_joint_path(lambda x: True, [-0.5, 0.5, 0.0], [0.5, 0.5, 0.0], LOWER, UPPER)
    assert plan.exact and len(plan.path) == 2


def test_invalid_ends_and_no_path_are_statuses():
    start, goal = np.array([-0.8, 0.0, 0.0]), np.array([0.8, 0.0, 0.0])
    assert plan_joint_path(outside_ball, [0.1, 0.0, 0.0], goal, LOWER, UPPER).status == "invalid start"
    assert plan_joint_path(outside_ball, start, [0.0, 0.2, 0.0], LOWER, UPPER).status == "invalid goal"
    assert plan_joint_path(outside_ball, [1.5, 0.0, 0.0], goal, LOWER, UPPER).status == "invalid start"
    wall = lambda x: abs(x[0]) > 0.1
    plan = plan_joint_path(wall, start, goal, LOWER, UPPER, max_checks=2000, time_limit_s=10.0)
    assert plan.status == "no path" and plan.path is None and plan.raw_path is None
    assert plan.checks >= 2000


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="simplification"):
        plan_joint_path(outside_ball, -0.8 * np.ones(3), 0.8 * np.ones(3), LOWER, UPPER,
                        simplify="magic")
    with pytest.raises(ValueError, match="lower < upper"):
        plan_joint_path(outside_ball, -0.8 * np.ones(3), 0.8 * np.ones(3), LOWER, LOWER)
    with pytest.raises(ValueError, match="same length"):
        plan_joint_path(outside_ball, [0.8], 0.8 * np.ones(3), LOWER, UPPER)
