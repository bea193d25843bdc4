"""Walking-pattern speed: footsteps for a 10 m walk, preview control of 10 s of walking.

Run with ``pytest benchmarks/test_bench_walking.py --benchmark-enable``. Issue 11's targets:
footsteps for all walks of a ``paper_lab`` plan <= 0.3 s (a 10 m walk is longer than any of
them), preview control <= 20 ms per 10 s of walking. ``extra_info`` records the footstep
count and the walking time covered.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp.walking.footsteps import FootstepPlan, plan_footsteps
from envmanip_tamp.walking.pattern import walking_pattern
from envmanip_tamp.walking.preview import preview_control, preview_gains
from envmanip_tamp.walking.zmp import CONTROL_PERIOD, support_phases, zmp_reference
from envmanip_tamp.world.footprint import Footprint, separation
from envmanip_tamp.world.robot import load_robot_description
from envmanip_tamp.world.shapes import Pose2D

GEOMETRY = Path(__file__).resolve().parents[1] / "geometry"
TEN_METRES = np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [4.0, 0.0, 1.5708], [4.0, 3.0, 1.5708],
                       [4.0, 3.0, 0.0], [7.0, 3.0, 0.0]])
# Obstacles along the walk, so that each sole is tested against a few footprints.
OBSTACLES = [Footprint.rectangle(Pose2D(x, y), 0.4, 0.3)
             for x, y in ((2.0, 0.5), (2.0, -0.5), (4.6, 1.5), (5.5, 3.5), (6.0, 2.5))]


@pytest.fixture(scope="module")
def params():
    return load_robot_description(GEOMETRY / "robots" / "hrp2.yaml",
                                  allowed_roots=[GEOMETRY]).walking


def collides(footprint: Footprint) -> bool:
    return any(separation(footprint, obstacle) < 0.0 for obstacle in OBSTACLES)


def test_bench_footsteps_10m_walk(benchmark, params):
    plan = benchmark(plan_footsteps, TEN_METRES, params, collides)
    assert isinstance(plan, FootstepPlan)
    benchmark.extra_info["footsteps"] = len(plan.footsteps)
    benchmark.extra_info["walking_time_s"] = plan.duration


def test_bench_preview_control_10s(benchmark, params):
    plan = plan_footsteps(TEN_METRES, params, collides)
    reference = zmp_reference(support_phases(plan.footsteps, plan.start, params, 1.0))
    samples = round(10.0 / CONTROL_PERIOD) + 1
    gains = preview_gains(CONTROL_PERIOD, params.com_height)  # cached, as in a planning run
    trajectory = benchmark(preview_control, reference[:samples, 1:], gains)
    assert trajectory.com.shape == (samples, 2)
    benchmark.extra_info["walking_time_s"] = 10.0


def test_bench_walking_pattern_10m_walk(benchmark, params):
    """The whole pattern of the 10 m walk: reference, preview control, ZMP check, resampling."""
    plan = plan_footsteps(TEN_METRES, params, collides)
    pattern = benchmark(walking_pattern, plan.footsteps, plan.start, params)
    benchmark.extra_info["walking_time_s"] = pattern.duration
    benchmark.extra_info["zmp_margin_m"] = pattern.margin.margin


def test_bench_walking_motion_2m_walk(benchmark):
    """The whole-body motion of a straight 2 m walk: one IK solve a sample (0.05 s), warm
    started. Issue 11's target is <= 1.5 s for the walks of a ``paper_lab`` plan (about
    12 m): extrapolate by ``samples``; ``extra_info`` records them and the IK steps taken."""
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
    from envmanip_tamp.walking.motion import WalkingMotion, walking_motion

    description = load_robot_description(GEOMETRY / "robots" / "hrp2.yaml",
                                         allowed_roots=[GEOMETRY])
    params = description.walking
    robot = PinocchioRobot(description)
    plan = plan_footsteps(np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]), params, lambda _f: False)
    pattern = walking_pattern(plan.footsteps, plan.start, params)
    motion = benchmark(walking_motion, robot, plan, pattern, params)
    assert isinstance(motion, WalkingMotion)
    benchmark.extra_info["samples"] = len(motion.t)
    benchmark.extra_info["walking_time_s"] = pattern.duration
    benchmark.extra_info["ik_steps_per_sample"] = float(motion.iterations.mean())
