"""The walking pattern: ZMP reference, CoM by preview control, ZMP inside the support polygon."""

from __future__ import annotations

import math

import numpy as np
import pytest

from envmanip_tamp.walking.footsteps import FootstepPlan, plan_footsteps
from envmanip_tamp.walking.pattern import HeldMass, walking_pattern
from envmanip_tamp.walking.preview import PREVIEW_TIME
from envmanip_tamp.walking.zmp import ZMP_MARGIN, support_phases, zmp_margin, zmp_reference
from tests.walking.floors import free

WALKS = {
    "straight 2 m": np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]),
    "90 degree turn": np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, math.pi / 2],
                                [1.0, 1.0, math.pi / 2]]),
    "sidestep": np.array([[0.0, 0.0, 0.0], [0.0, 0.5, 0.0]]),
}


def footsteps(params, walk: str) -> FootstepPlan:
    plan = plan_footsteps(WALKS[walk], params, free)
    assert isinstance(plan, FootstepPlan)
    return plan


@pytest.mark.parametrize("walk", sorted(WALKS))
def test_zmp_stays_in_the_support_polygon_with_the_margin(params, walk):
    plan = footsteps(params, walk)
    pattern = walking_pattern(plan.footsteps, plan.start, params)
    assert pattern.margin.margin >= ZMP_MARGIN, pattern.margin.describe()
    # the check covers every control period of the walk
    assert len(pattern.control_zmp) == round(pattern.duration / 0.005) + 1


@pytest.mark.parametrize("walk", sorted(WALKS))
def test_zmp_tracks_the_reference_after_the_preview_window(params, walk):
    plan = footsteps(params, walk)
    pattern = walking_pattern(plan.footsteps, plan.start, params)
    phases = support_phases(plan.footsteps, plan.start, params, 1.0)
    reference = zmp_reference(phases)
    late = reference[:, 0] > PREVIEW_TIME
    error = np.abs(pattern.control_zmp[late, 1:] - reference[late, 1:]).max()
    assert error < 0.01


@pytest.mark.parametrize("walk", sorted(WALKS))
def test_com_ends_at_rest_above_the_final_stance(params, walk):
    plan = footsteps(params, walk)
    pattern = walking_pattern(plan.footsteps, plan.start, params)
    assert pattern.com[-1, 1:3] == pytest.approx(plan.stance.midpoint(), abs=0.002)
    assert pattern.com[0, 1:3] == pytest.approx(plan.start.midpoint(), abs=1e-9)
    assert np.all(pattern.com[:, 3] == params.com_height)


def test_rows_are_sampled_at_the_plan_period(params):
    plan = footsteps(params, "straight 2 m")
    pattern = walking_pattern(plan.footsteps, plan.start, params, dt=0.05)
    assert pattern.zmp.shape[1] == 3 and pattern.com.shape[1] == 4
    assert np.allclose(np.diff(pattern.com[:, 0]), 0.05)
    assert pattern.com[-1, 0] == pytest.approx(pattern.duration)
    assert pattern.duration == pytest.approx(plan.duration + params.double_support + 1.0)


def test_reference_sits_on_the_support_sole_in_single_support(params):
    plan = footsteps(params, "90 degree turn")
    phases = support_phases(plan.footsteps, plan.start, params, 1.0)
    reference = zmp_reference(phases)
    singles = [p for p in phases if len(p.soles) == 1]
    assert len(singles) == len(plan.footsteps)
    for phase in singles:
        rows = reference[(reference[:, 0] >= phase.start) & (reference[:, 0] <= phase.end)]
        sole = phase.soles[0]
        assert np.allclose(rows[:, 1:], [sole.x, sole.y])


def test_margin_check_finds_a_zmp_outside_the_sole(params):
    plan = footsteps(params, "straight 2 m")
    pattern = walking_pattern(plan.footsteps, plan.start, params)
    single = next(i for i, p in enumerate(pattern.phases) if len(p.soles) == 1)
    phase = pattern.phases[single]
    mutated = pattern.control_zmp.copy()
    k = int(np.searchsorted(mutated[:, 0], (phase.start + phase.end) / 2))
    sole = phase.soles[0]
    mutated[k, 1:] = (sole.x, sole.y + 0.075)  # 0.5 cm beyond the sole's side (half width 0.07)
    worst = zmp_margin(mutated, pattern.phases, params)
    assert worst.phase == single and worst.t == pytest.approx(mutated[k, 0])
    assert worst.margin == pytest.approx(-0.005, abs=1e-6)
    mutated[k, 2] = sole.y + 0.067  # 3 mm inside the edge: inside, but not by the 1 cm margin
    assert 0.0 < zmp_margin(mutated, pattern.phases, params).margin < ZMP_MARGIN


def test_held_object_moves_the_robot_com_back_and_stays_balanced(params):
    plan = footsteps(params, "straight 2 m")
    load = HeldMass(mass=4.0, position=(0.35, 0.0, 0.9), robot_mass=58.0)
    free_pattern = walking_pattern(plan.footsteps, plan.start, params)
    held = walking_pattern(plan.footsteps, plan.start, params, load=load)
    assert held.margin.margin >= ZMP_MARGIN
    share = 4.0 / 62.0
    shift = share * (0.35 - params.sole_forward)
    # the robot's own CoM stands behind the feet's midpoint so that the whole is above it
    assert held.com[-1, 1] == pytest.approx(plan.stance.midpoint()[0] - shift, abs=0.002)
    assert free_pattern.com[-1, 1] - held.com[-1, 1] == pytest.approx(shift, abs=0.002)
