"""The walking pattern of one walk: ZMP reference, CoM trajectory, and their ZMP check.

:func:`walking_pattern` chains :func:`~envmanip_tamp.walking.zmp.support_phases`, the ZMP
reference at the control period (5 ms), :func:`~envmanip_tamp.walking.preview.preview_control`
of the cart-table model, and :func:`~envmanip_tamp.walking.zmp.zmp_margin` of the ZMP
computed back from the CoM; it returns the rows the plan file stores (`docs/contract.md` section 3b),
resampled at the plan's period.

Holding an object (:class:`HeldMass`) is modelled simply: the object is a point mass fixed
in the base frame, which moves with the robot's CoM (the CoM offset from the base does not
change while walking, and the walking yaw is the mean yaw of the feet). The cart-table
model is then the *combined* CoM, of mass ``M + m`` at height ``(M z_c + m z_o)/(M + m)``,
planned on the ZMP reference; the robot's own CoM (what the whole-body IK tracks) is the
combined one moved back by ``m/(M + m)`` times the object's horizontal offset from it. The
object's own rotational inertia and the arms' motion are neglected. Pushing is quasi-static
and uses no load.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.walking.preview import PREVIEW_TIME, preview_control, preview_gains
from envmanip_tamp.walking.steps import Feet, Footstep
from envmanip_tamp.walking.zmp import (
    CONTROL_PERIOD,
    SupportPhase,
    ZmpMargin,
    support_phases,
    zmp_margin,
    zmp_reference,
)
from envmanip_tamp.world.walking_params import WalkingParameters

SETTLE = 1.0
"""Time (s) the pattern stands on the final stance after the ZMP reaches its midpoint, for
the CoM to come to rest above it (within 1 mm for HRP-2)."""

PLAN_PERIOD = 0.05
"""Default output period (s) of the pattern's rows."""


@dataclass(frozen=True, slots=True)
class HeldMass:
    """A lifted object as a point mass: ``mass`` (kg) at ``position`` (m) in the base frame
    (x forward, y left, z above the floor), and the robot's own ``robot_mass`` (kg)."""

    mass: float
    position: tuple[float, float, float]
    robot_mass: float

    def __post_init__(self) -> None:
        if not (self.mass >= 0.0 and self.robot_mass > 0.0 and len(self.position) == 3):
            raise ValueError(f"held mass: need mass >= 0, robot_mass > 0, a 3-D position; got {self}")


@dataclass(frozen=True, slots=True, eq=False)
class WalkingPattern:
    """A walk's balanced pattern.

    zmp: rows [t, x, y] every ``dt`` (s; m): the ZMP of the cart-table, computed back from
    the CoM trajectory. zmp_reference: the same rows of the reference. com: rows
    [t, x, y, z] every ``dt``: the robot's own CoM (m). duration: s. phases: the support
    phases. margin: the worst ZMP sample at the control period (5 ms) against the support
    polygons. control_zmp: rows [t, x, y] of that ZMP at the control period.
    """

    dt: float
    zmp: np.ndarray
    zmp_reference: np.ndarray
    com: np.ndarray
    duration: float
    phases: tuple[SupportPhase, ...]
    margin: ZmpMargin
    control_zmp: np.ndarray


def walking_pattern(footsteps: Sequence[Footstep], start: Feet, params: WalkingParameters, *,
                    load: HeldMass | None = None, dt: float = PLAN_PERIOD,
                    control_dt: float = CONTROL_PERIOD, preview: float = PREVIEW_TIME,
                    settle: float = SETTLE, start_com: tuple[float, float] | None = None,
                    end_com: tuple[float, float] | None = None) -> WalkingPattern:
    """The pattern of walking ``footsteps`` from the ``start`` feet (see the module docstring).

    dt: output period (s); control_dt: control period of the preview controller (s);
    preview: horizon (s); settle: standing time (s) at the end; load: a held object.
    start_com, end_com: the robot's own CoM (x, y; m) in the postures the walk begins and
    ends in (default: above the feet's midpoint); the pattern starts at rest there and
    comes to rest there.
    """
    yaw = _walking_yaw(footsteps, start, np.array([0.0, float(footsteps[-1].t) if footsteps else 0.0]))
    height, share, local = params.com_height, 0.0, np.zeros(2)
    if load is not None and load.mass > 0.0:
        share = load.mass / (load.mass + load.robot_mass)
        height = (1.0 - share) * params.com_height + share * load.position[2]
        local = np.array([load.position[0] - params.sole_forward, load.position[1]])
    phases = support_phases(footsteps, start, params, settle,
                            start_point=combined_com(start_com, float(yaw[0]), params, load),
                            end_point=combined_com(end_com, float(yaw[-1]), params, load))
    reference = zmp_reference(phases, control_dt)
    times = reference[:, 0]
    offset = np.zeros((len(times), 2))
    if share > 0.0:
        yaws = _walking_yaw(footsteps, start, times)
        c, s = np.cos(yaws), np.sin(yaws)
        offset = share * np.column_stack([c * local[0] - s * local[1], s * local[0] + c * local[1]])
    gains = preview_gains(float(control_dt), float(height), float(preview))
    cart = preview_control(reference[:, 1:], gains)
    control_zmp = np.column_stack([times, cart.zmp])
    robot_com = cart.com - offset
    out_t = np.arange(math.floor(times[-1] / dt + 1e-9) + 1) * dt
    if out_t[-1] < times[-1] - 1e-9:
        out_t = np.append(out_t, times[-1])

    def resample(values: np.ndarray) -> np.ndarray:
        return np.column_stack([out_t] + [np.interp(out_t, times, v) for v in values.T])

    com = resample(robot_com)
    return WalkingPattern(
        dt=dt,
        zmp=resample(cart.zmp),
        zmp_reference=resample(reference[:, 1:]),
        com=np.column_stack([com, np.full(len(out_t), params.com_height)]),
        duration=float(times[-1]),
        phases=phases,
        margin=zmp_margin(control_zmp, phases, params),
        control_zmp=control_zmp,
    )


def combined_com(com: tuple[float, float] | None, yaw: float, params: WalkingParameters,
                 load: HeldMass | None) -> tuple[float, float] | None:
    """The CoM (x, y; m) of the robot, whose own CoM is at ``com``, and the ``load`` it holds
    while its body heads ``yaw`` (rad): ``com`` itself without a load (None stays None)."""
    if com is None:
        return None
    if load is None or load.mass <= 0.0:
        return (float(com[0]), float(com[1]))
    share = load.mass / (load.mass + load.robot_mass)
    lx, ly = load.position[0] - params.sole_forward, load.position[1]
    c, s = math.cos(yaw), math.sin(yaw)
    return (float(com[0]) + share * (c * lx - s * ly), float(com[1]) + share * (s * lx + c * ly))


def _walking_yaw(footsteps: Sequence[Footstep], start: Feet, times: np.ndarray) -> np.ndarray:
    """The heading (rad) of the walking body at ``times``: the mean yaw of the two feet,
    interpolated linearly from one landing to the next."""
    feet = start
    knots_t, knots_yaw = [0.0], [_mean_yaw(feet)]
    for step in footsteps:
        feet = feet.moved(step.side, step.pose)
        previous = knots_yaw[-1]
        yaw = _mean_yaw(feet)
        knots_t.append(step.t)
        knots_yaw.append(previous + math.remainder(yaw - previous, 2.0 * math.pi))
    return np.interp(times, knots_t, knots_yaw)


def _mean_yaw(feet: Feet) -> float:
    return math.atan2(math.sin(feet.left.yaw) + math.sin(feet.right.yaw),
                      math.cos(feet.left.yaw) + math.cos(feet.right.yaw))
