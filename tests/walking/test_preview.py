"""Preview control of the cart-table model (Kajita et al., ICRA 2003)."""

from __future__ import annotations

import numpy as np
import pytest

from envmanip_tamp.walking.preview import PREVIEW_TIME, preview_control, preview_gains

DT = 0.005


def recurrence(reference: np.ndarray, gains) -> np.ndarray:
    """Kajita 2003's control law, step by step for one axis, from rest at the origin."""
    x = np.zeros(3)
    error_sum = 0.0
    n = gains.horizon
    padded = np.concatenate([reference, np.full(n, reference[-1])])
    com = np.empty(len(reference))
    for k in range(len(reference)):
        com[k] = x[0]
        error_sum += gains.c @ x - reference[k]
        u = -gains.gi * error_sum - gains.gx @ x - gains.gp @ padded[k + 1:k + 1 + n]
        x = gains.a @ x + gains.b * u
    return com


def test_preview_gains_decay_to_zero_by_the_horizon(params):
    """Kajita 2003, Fig. 5: the preview gains peak right ahead and vanish by ~1.6 s."""
    gains = preview_gains(DT, params.com_height)
    assert gains.horizon == round(PREVIEW_TIME / DT)
    peak = np.abs(gains.gp).max()
    assert np.all(gains.gp < 0.0)
    assert abs(gains.gp[-1]) < 0.01 * peak
    assert np.argmax(np.abs(gains.gp)) * DT < 0.2
    # the previewed reference and the state feedback balance (a standing CoM stays put)
    assert -gains.gp.sum() == pytest.approx(gains.gx[0], rel=0.01)


def test_gains_are_cached_per_model(params):
    assert preview_gains(DT, params.com_height) is preview_gains(DT, params.com_height)
    assert preview_gains(DT, params.com_height) is not preview_gains(DT, params.com_height + 0.1)


def test_filtered_closed_loop_equals_the_control_law(params):
    gains = preview_gains(DT, params.com_height)
    t = np.arange(0, 4.0, DT)
    reference = np.where(t > 1.7, 0.1, 0.0) + np.where(t > 2.5, -0.05, 0.0)
    expected = recurrence(reference, gains)
    trajectory = preview_control(np.column_stack([reference, -reference]), gains)
    assert np.allclose(trajectory.com[:, 0], expected, atol=1e-9)
    assert np.allclose(trajectory.com[:, 1], -expected, atol=1e-9)


def test_zmp_follows_a_step_of_the_reference(params):
    gains = preview_gains(DT, params.com_height)
    t = np.arange(0, 6.0, DT)
    reference = np.column_stack([np.where(t >= 2.0, 0.1, 0.0), np.zeros_like(t)])
    trajectory = preview_control(reference, gains)
    away = np.abs(t - 2.0) > 0.05
    assert np.abs(trajectory.zmp - reference)[away].max() < 0.005
    assert trajectory.com[-1] == pytest.approx([0.1, 0.0], abs=1e-4)
    # the CoM moves before the ZMP does: that is what previewing buys
    assert 0.01 < trajectory.com[int(1.9 / DT), 0] < 0.09
    zmp = trajectory.com[:, 0] - params.com_height / 9.81 * trajectory.com_acceleration[:, 0]
    assert np.allclose(zmp, trajectory.zmp[:, 0])


def test_reference_away_from_the_origin_is_tracked_from_rest(params):
    gains = preview_gains(DT, params.com_height)
    reference = np.tile([5.0, -3.0], (800, 1))
    trajectory = preview_control(reference, gains)
    assert np.allclose(trajectory.com, reference, atol=1e-12)
