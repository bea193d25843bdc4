"""Support phases of a footstep sequence, the ZMP reference through them, and the ZMP check.

Timeline of a walk with footsteps landing at ``t_0 < t_1 < ...`` (s from the walk's start;
``Ts`` single support, ``Td`` double support of the walking parameters):

- double support ``[t_{k-1}, t_k - Ts]`` (``t_{-1} = 0``): both feet on the floor; the ZMP
  reference moves linearly, over the last ``Td`` of the interval, from the previous support
  point (the start feet's midpoint for the first step) to the centre of the sole that will
  carry the robot; before that it stands still (the first double support is longer: the
  CoM needs the preview's anticipation to start moving, see
  :data:`~envmanip_tamp.walking.footsteps.START_HOLD`);
- single support ``[t_k - Ts, t_k]``: the swing foot is in the air, the ZMP reference stays
  at the centre of the support sole;
- after the last landing, a double support of ``Td`` brings the reference to the final
  feet's midpoint, where it stays for ``settle`` seconds, so that the CoM comes to rest
  above it.

The ZMP must stay inside the support polygon, the ``sole`` rectangle(s) of the walking
parameters on the floor (the sole in single support, the convex hull of both soles in
double support), with a margin of :data:`ZMP_MARGIN` (Kajita et al., ICRA 2003, keep it
inside the sole; the 1 cm margin is issue 11's). :func:`zmp_margin` measures the worst one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.walking.steps import Feet, Footstep, other
from envmanip_tamp.world.footprint import convex_hull
from envmanip_tamp.world.shapes import Box, Pose2D
from envmanip_tamp.world.walking_params import WalkingParameters

ZMP_MARGIN = 0.01
"""Required distance (m) of the ZMP inside the support polygon's boundary."""

CONTROL_PERIOD = 0.005
"""Control period (s) at which the ZMP reference is sampled and checked."""

START_CLEARANCE = 0.03
"""Room (m) beyond the ZMP margin a walking pattern starts with inside the double-support
polygon (`walking_start`): the preview controller moves the ZMP a little before the CoM."""


@dataclass(frozen=True, slots=True)
class SupportPhase:
    """A time interval ``[start, end]`` (s) with the ``soles`` (floor poses) on the floor.

    One sole: single support; two: double support. The ZMP reference moves linearly from
    ``zmp_from`` to ``zmp_to`` (m) over the phase. ``walking`` is False for a standing
    transition to or from a neighbouring step's posture (``lead`` and ``tail`` of
    :func:`support_phases`): there the robot moves slowly, balanced statically (its CoM over
    the support polygon, as in every manipulation motion), and the ZMP criterion does not
    apply.
    """

    start: float
    end: float
    soles: tuple[Pose2D, ...]
    zmp_from: tuple[float, float]
    zmp_to: tuple[float, float]
    walking: bool = True


@dataclass(frozen=True, slots=True)
class ZmpMargin:
    """The worst ZMP sample: its ``margin`` (m, signed distance inside the support polygon,
    negative outside), time ``t`` (s), position ``x``, ``y`` (m) and ``phase`` index."""

    margin: float
    t: float
    x: float
    y: float
    phase: int

    def describe(self) -> str:
        """A one-line account, for validation messages."""
        return (f"ZMP ({self.x:.3f}, {self.y:.3f}) at t = {self.t:.3f} s is "
                f"{self.margin * 1000:.1f} mm inside the support polygon of phase {self.phase}")


def support_phases(footsteps: Sequence[Footstep], start: Feet, params: WalkingParameters,
                   settle: float, *, start_point: tuple[float, float] | None = None,
                   end_point: tuple[float, float] | None = None, lead: float = 0.0,
                   tail: float = 0.0) -> tuple[SupportPhase, ...]:
    """The support phases of walking ``footsteps`` from the ``start`` feet, ``settle`` s of
    standing at the end included (see the module docstring).

    start_point, end_point: where the ZMP stands (m) in the postures the walk begins and
    ends in (default: the feet's midpoint). lead, tail: the seconds of a standing transition
    (a phase that is not ``walking``: the robot moves quasi-statically) from ``start_point``
    to the midpoint before the walk (the first footstep's time must leave room for it), and
    from the midpoint to ``end_point`` after it; without one (0) the walk's ZMP reference
    starts (ends) at that point itself.
    """
    feet = start
    point = feet.midpoint()
    previous = 0.0
    phases: list[SupportPhase] = []
    both = (feet.left, feet.right)
    if start_point is not None:
        start_point = (float(start_point[0]), float(start_point[1]))
        if lead > 0.0:
            phases.append(SupportPhase(0.0, lead, both, start_point, point, walking=False))
            previous = lead
        else:
            point = start_point
    single = params.single_support
    for step in footsteps:
        support = feet.of(other(step.side))
        centre = (support.x, support.y)
        lift = step.t - single
        if lift < previous - 1e-9:
            raise ValueError(f"footstep at t = {step.t} s lands less than one single support "
                             f"after {previous} s")
        both = (feet.left, feet.right)
        shift = max(previous, lift - params.double_support)
        if shift > previous + 1e-9:  # a longer double support: stand still, then shift
            phases.append(SupportPhase(previous, shift, both, point, point))
        phases.append(SupportPhase(shift, lift, both, point, centre))
        phases.append(SupportPhase(lift, step.t, (support,), centre, centre))
        feet = feet.moved(step.side, step.pose)
        point, previous = centre, step.t
    final = feet.midpoint()
    if end_point is not None:
        end_point = (float(end_point[0]), float(end_point[1]))
        if tail <= 0.0:
            final = end_point
    both = (feet.left, feet.right)
    if footsteps:
        phases.append(SupportPhase(previous, previous + params.double_support, both, point, final))
        previous += params.double_support
    phases.append(SupportPhase(previous, previous + settle, both, final, final))
    if end_point is not None and tail > 0.0:
        previous += settle
        phases.append(SupportPhase(previous, previous + tail, both, final, end_point, walking=False))
    return tuple(phases)


def zmp_reference(phases: Sequence[SupportPhase], dt: float = CONTROL_PERIOD) -> np.ndarray:
    """The ZMP reference every ``dt`` (s) from 0 to the last phase's end: rows [t, x, y]."""
    end = phases[-1].end
    times = np.arange(round(end / dt) + 1) * dt
    knots_t = [phases[0].start]
    knots_xy = [phases[0].zmp_from]
    for phase in phases:
        knots_t += [phase.start, phase.end]
        knots_xy += [phase.zmp_from, phase.zmp_to]
    knots_t_arr = np.asarray(knots_t[1:])
    knots = np.asarray(knots_xy[1:])
    x = np.interp(times, knots_t_arr, knots[:, 0])
    y = np.interp(times, knots_t_arr, knots[:, 1])
    return np.column_stack([times, x, y])


def support_polygon(phase: SupportPhase, params: WalkingParameters) -> np.ndarray:
    """The phase's support polygon (N, 2), counter-clockwise: its soles' ``sole`` rectangles,
    their convex hull in double support (m)."""
    corners = Box((params.sole[0], params.sole[1], 1.0)).footprint_corners()
    points = np.vstack([pose.transform_points(corners) for pose in phase.soles])
    if len(phase.soles) == 1:
        return points
    return convex_hull(points)


def walking_start(point: tuple[float, float], feet: Feet, params: WalkingParameters,
                  clearance: float = START_CLEARANCE) -> tuple[float, float]:
    """Where a walk that begins (or ends) in a posture whose CoM stands over ``point`` (m)
    starts its pattern: ``point`` itself if it is at least :data:`ZMP_MARGIN` + ``clearance``
    inside the feet's double-support polygon, else the point that far inside on the way
    from ``point`` to the feet's midpoint (the midpoint if none is): the smallest CoM shift
    that leaves the pattern room to start."""
    polygon = support_polygon(SupportPhase(0.0, 0.0, (feet.left, feet.right), point, point), params)
    need = ZMP_MARGIN + clearance
    mid = np.asarray(feet.midpoint(), dtype=float)
    p = np.asarray(point, dtype=float)
    if polygon_margins(polygon, p[None, :])[0] >= need:
        return (float(p[0]), float(p[1]))
    if polygon_margins(polygon, mid[None, :])[0] < need:
        return (float(mid[0]), float(mid[1]))
    lo, hi = 0.0, 1.0  # share of the way to the midpoint: lo fails, hi passes
    for _ in range(30):
        share = (lo + hi) / 2.0
        if polygon_margins(polygon, (p + share * (mid - p))[None, :])[0] >= need:
            hi = share
        else:
            lo = share
    q = p + hi * (mid - p)
    return (float(q[0]), float(q[1]))


def polygon_margins(polygon: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Signed distances (m) of (M, 2) ``points`` to a counter-clockwise convex ``polygon``'s
    boundary: positive inside, negative outside."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    lengths = np.linalg.norm(edges, axis=1)
    rel = points[:, None, :] - polygon[None, :, :]
    line = (edges[None, :, 0] * rel[:, :, 1] - edges[None, :, 1] * rel[:, :, 0]) / lengths
    inside = line.min(axis=1)
    outside = ~(inside >= 0.0)
    if np.any(outside):
        r = rel[outside]
        t = np.clip(np.einsum("mij,ij->mi", r, edges) / lengths**2, 0.0, 1.0)
        nearest = t[:, :, None] * edges[None, :, :] - r
        inside[outside] = -np.linalg.norm(nearest, axis=2).min(axis=1)
    return inside


def zmp_margin(zmp: np.ndarray, phases: Sequence[SupportPhase],
               params: WalkingParameters) -> ZmpMargin:
    """The worst sample of a ZMP trajectory (rows [t, x, y], s and m) against the support
    polygons of ``phases``; a sample on a phase boundary counts for both phases. Standing
    transitions (``phase.walking`` False) are not held to the ZMP criterion."""
    zmp = np.asarray(zmp, dtype=float)
    zmp = zmp[np.argsort(zmp[:, 0], kind="stable")]
    worst = ZmpMargin(np.inf, 0.0, 0.0, 0.0, -1)
    tol = 1e-9
    for index, phase in enumerate(phases):
        if not phase.walking:
            continue
        rows = zmp[int(np.searchsorted(zmp[:, 0], phase.start - tol, side="left")):
                   int(np.searchsorted(zmp[:, 0], phase.end + tol, side="right"))]
        if not len(rows):
            continue
        margins = polygon_margins(support_polygon(phase, params), rows[:, 1:3])
        k = int(np.argmin(margins))
        if margins[k] < worst.margin:
            worst = ZmpMargin(float(margins[k]), float(rows[k, 0]), float(rows[k, 1]),
                              float(rows[k, 2]), index)
    return worst
