"""The displacing obstacle location search: the chosen pose is in range, off every
corridor, collision-free, reached by a collision-free carrying motion, and the closest."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from envmanip_tamp.samplers.base import Budget, Failure
from envmanip_tamp.samplers.displacement_location import (
    compose,
    interpolate,
    relative,
    search_displacement_location,
)
from envmanip_tamp.samplers.walking_path import densify
from envmanip_tamp.world.footprint import Footprint, overlaps
from envmanip_tamp.world.shapes import Box, Pose2D

CHAIR = Box((0.45, 0.45, 0.9))
ROBOT = (0.36, 0.62)
BUDGET = Budget(attempts=500, time_s=10.0)


class StripCorridor:
    """A straight corridor: the robot's footprint (heading along the strip) swept from
    ``a`` to ``b`` is exactly a rectangle."""

    def __init__(self, a: Pose2D, b: Pose2D, width: float = 0.62):
        mid = Pose2D((a.x + b.x) / 2, (a.y + b.y) / 2, math.atan2(b.y - a.y, b.x - a.x))
        self.strip = Footprint.rectangle(mid, a.distance_to(b) + 0.36, width)

    def overlaps(self, footprint: Footprint) -> bool:
        return overlaps(self.strip, footprint, 0.0)


def room(walls: list[Footprint]):
    """Free-space tests of a 6 x 4 m room with ``walls``."""

    def object_free(pose: Pose2D) -> bool:
        fp = Footprint.of_shape(CHAIR, pose)
        return fp.inside_rectangle((0, 0), (6, 4)) and not any(overlaps(fp, w) for w in walls)

    def robot_free(pose: Pose2D) -> bool:
        fp = Footprint.rectangle(pose, *ROBOT)
        return fp.inside_rectangle((0, 0), (6, 4)) and not any(overlaps(fp, w) for w in walls)

    return object_free, robot_free


def test_relative_and_compose_are_inverse():
    frame, pose = Pose2D(1.0, 2.0, 0.7), Pose2D(-0.3, 0.4, -2.0)
    back = compose(frame, relative(frame, pose))
    assert (back.x, back.y) == pytest.approx((pose.x, pose.y))
    assert math.cos(back.yaw - pose.yaw) == pytest.approx(1.0)


def test_chosen_pose_is_off_the_corridor_in_range_and_closest():
    chair = Pose2D(3.0, 2.0, 0.0)
    stance = Pose2D(2.45, 2.0, 0.0)  # behind the backrest, facing +x
    corridor = StripCorridor(Pose2D(0.5, 2.0, 0.0), Pose2D(5.5, 2.0, 0.0))
    object_free, robot_free = room([])
    out = search_displacement_location(CHAIR, chair, stance, 1.5, object_free=object_free,
                                       robot_free=robot_free, corridors=[corridor], budget=BUDGET)
    assert out.ok, out
    d = out.value
    assert not corridor.overlaps(Footprint.of_shape(CHAIR, d.to_pose))
    assert d.distance <= 1.5 + 1e-9
    # the corridor half-width (0.31) plus the chair's half-size (0.225) is the least offset
    assert 0.53 <= abs(d.to_pose.y - 2.0) <= 0.70
    assert d.object_path[0] == chair and d.object_path[-1] == d.to_pose
    assert d.base_path[0] == stance and d.base_path[-1] == d.release_stance
    # the robot keeps its grip: same relative pose at release as at the stance
    grip0, grip1 = relative(chair, stance), relative(d.to_pose, d.release_stance)
    assert (grip1.x, grip1.y) == pytest.approx((grip0.x, grip0.y), abs=1e-9)
    for q, p in zip(interpolate(d.base_path[0], d.base_path[-1]), interpolate(d.object_path[0], d.object_path[-1])):
        assert robot_free(q) and object_free(p)


def test_later_corridors_are_kept_free_too():
    chair = Pose2D(3.0, 2.0, 0.0)
    stance = Pose2D(2.45, 2.0, 0.0)
    now = StripCorridor(Pose2D(0.5, 2.0, 0.0), Pose2D(5.5, 2.0, 0.0))
    object_free, robot_free = room([])
    first = search_displacement_location(CHAIR, chair, stance, 1.5, object_free=object_free,
                                         robot_free=robot_free, corridors=[now], budget=BUDGET).value
    later = StripCorridor(Pose2D(first.to_pose.x, 0.3, math.pi / 2), Pose2D(first.to_pose.x, 3.7, math.pi / 2))
    second = search_displacement_location(CHAIR, chair, stance, 1.5, object_free=object_free,
                                          robot_free=robot_free, corridors=[now, later], budget=BUDGET)
    assert second.ok
    assert not later.overlaps(Footprint.of_shape(CHAIR, second.value.to_pose))
    assert second.value.distance >= first.distance


def test_collisions_are_avoided_and_reported_when_nothing_fits():
    chair = Pose2D(3.0, 2.0, 0.0)
    stance = Pose2D(2.45, 2.0, 0.0)
    corridor = StripCorridor(Pose2D(0.5, 2.0, 0.0), Pose2D(5.5, 2.0, 0.0), width=3.9)
    object_free, robot_free = room([])
    out = search_displacement_location(CHAIR, chair, stance, 1.5, object_free=object_free,
                                       robot_free=robot_free, corridors=[corridor], budget=BUDGET)
    assert not out.ok and out.failure is Failure.NO_CANDIDATE
    assert "corridor" in out.detail


def test_carrying_motion_must_be_clear():
    chair = Pose2D(3.0, 2.0, 0.0)
    stance = Pose2D(2.45, 2.0, 0.0)
    corridor = StripCorridor(Pose2D(0.5, 2.0, 0.0), Pose2D(5.5, 2.0, 0.0))
    # a wall just north of the corridor: the chair must go south
    wall = Footprint.rectangle(Pose2D(3.0, 2.9, 0.0), 4.0, 0.3)
    object_free, robot_free = room([wall])
    out = search_displacement_location(CHAIR, chair, stance, 1.5, object_free=object_free,
                                       robot_free=robot_free, corridors=[corridor], budget=BUDGET)
    assert out.ok and out.value.to_pose.y < 2.0


def test_an_expired_budget_fails_at_once_without_testing_a_candidate():
    asked = []
    object_free, robot_free = room([])
    out = search_displacement_location(
        CHAIR, Pose2D(3.0, 2.0, 0.0), Pose2D(2.45, 2.0, 0.0), 1.5,
        object_free=lambda p: asked.append(p) or object_free(p), robot_free=robot_free, corridors=[],
        budget=BUDGET.until(time.perf_counter() - 1.0))
    assert out.failure is Failure.BUDGET and asked == []


def test_a_blocked_carry_is_planned_before_the_release_check_which_only_clear_carries_get():
    chair = Pose2D(3.0, 2.0, 0.0)
    stance = Pose2D(2.45, 2.0, 0.0)
    corridor = StripCorridor(Pose2D(0.5, 2.0, 0.0), Pose2D(5.5, 2.0, 0.0))
    object_free, robot_free = room([Footprint.rectangle(Pose2D(3.0, 2.9, 0.0), 4.0, 0.3)])  # go south

    def robot_free_off_the_ditch(pose: Pose2D) -> bool:  # a ditch every straight carry south crosses
        return robot_free(pose) and not 1.6 < pose.y < 1.95

    events: list[tuple[str, Pose2D]] = []

    def release_free(at: Pose2D) -> bool:
        events.append(("release", at))
        assert robot_free_off_the_ditch(at)  # only candidates that passed the cheaper tests
        return len(events) % 3 == 0

    def plan_carry(a: Pose2D, b: Pose2D):
        events.append(("plan", b))
        # no way round the ditch

    out = search_displacement_location(CHAIR, chair, stance, 1.5, object_free=object_free,
                                       robot_free=robot_free_off_the_ditch, corridors=[corridor], budget=BUDGET,
                                       release_free=release_free, plan_carry=plan_carry, planned_carries=3)
    assert out.ok  # a candidate whose carry turns the robot clear of the ditch
    plans = [k for k, (kind, _) in enumerate(events) if kind == "plan"]
    assert len(plans) == 3  # planned_carries: each try counts, whatever its release would say
    # a failed planned carry is not followed by a release check for its stance ...
    assert all(events[k + 1:k + 2] != [("release", events[k][1])] for k in plans)
    # ... the release checks are asked of carries that were clear, the last one accepted
    releases = [pose for kind, pose in events if kind == "release"]
    assert releases and releases[-1] == out.value.release_stance


def test_an_accepted_carry_passes_the_checks_validation_makes_densely():
    chair = Pose2D(3.0, 2.0, 0.0)
    stance = Pose2D(2.45, 2.0, 0.0)
    corridor = StripCorridor(Pose2D(0.5, 2.0, 0.0), Pose2D(5.5, 2.0, 0.0))
    object_free, robot_free = room([Footprint.rectangle(Pose2D(3.0, 2.9, 0.0), 4.0, 0.3),
                                    Footprint.rectangle(Pose2D(3.4, 1.05, 0.3), 0.2, 0.2)])
    out = search_displacement_location(CHAIR, chair, stance, 1.5, object_free=object_free, robot_free=robot_free,
                                       corridors=[corridor], budget=BUDGET,
                                       plan_carry=lambda a, b: [a, Pose2D((a.x + b.x) / 2, a.y, a.yaw), b])
    assert out.ok
    d = out.value
    base = densify(np.array([p.as_tuple() for p in d.base_path]), 0.02, 0.36)
    held = densify(np.array([p.as_tuple() for p in d.object_path]), 0.02, CHAIR.footprint_radius())
    assert all(robot_free(Pose2D(*p)) for p in base) and all(object_free(Pose2D(*p)) for p in held)
