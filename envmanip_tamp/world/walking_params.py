"""The ``walking:`` section of a robot description: how the robot steps and balances.

The section is optional: a robot without it has no walking pattern (its walks stay base
paths). Its fields, all SI (m, rad, s)::

    walking:
      sole: [0.22, 0.14]          # ZMP support rectangle of one sole (length, width), m
      foot_separation: 0.16       # lateral distance between the sole centres in a stance, m
      sole_forward: 0.0245        # sole centres ahead of the base pose in a stance, m
      step_limits: {forward: 0.22, backward: 0.10, outward: 0.12, inward: 0.02,
                    turn_out: 0.7, turn_in: 0.4}
      single_support: 0.7         # s, one foot on the floor while the other swings
      double_support: 0.1         # s, both feet on the floor between two steps
      swing_height: 0.05          # m, sole clearance at the top of a swing
      com_height: 0.7607          # m, CoM above the floor in the walking posture
      stepping_footprint: [0.46, 0.78]  # optional: the rectangle the robot keeps in while walking

Step limits bound where the swing foot may land in the frame of the support foot (the sole
centre's floor pose): ``forward`` / ``backward`` along it, ``outward`` beyond and ``inward``
short of the nominal ``foot_separation`` across it, and its yaw turned away from the body
(``turn_out``) or towards it (``turn_in``). The checks of
:func:`envmanip_tamp.walking.steps.step_violation` read them.

``stepping_footprint`` (length along the heading, width across, m; centred on the base pose,
optional) bounds the robot through the walking motion, stepping in place, sideways or back:
a bent knee of a swinging leg reaches ahead of the feet, and arms swaying with the CoM reach
to the sides, beyond the walking ``footprint`` of the base paths. With walking patterns (``--walking pattern``) the planner plans with the larger of
the two, so that every stance leaves the robot room to step (without it: the ``footprint``).

``sole`` must fit in every foot's ``size`` (the physical plate, which footstep collision
tests use); the ZMP is kept inside ``sole``. Problems are reported by the robot description
reader as one-line :class:`~envmanip_tamp.errors.InputError` naming file, line and field.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the reader's checker; imported lazily to keep the dependency one-way
    from envmanip_tamp.world.robot import _Checker

STEP_LIMIT_FIELDS = ("forward", "backward", "outward", "inward", "turn_out", "turn_in")
_FIELDS = ("sole", "foot_separation", "sole_forward", "step_limits", "single_support",
           "double_support", "swing_height", "com_height")


@dataclass(frozen=True, slots=True)
class StepLimits:
    """Where the swing foot may land relative to the support foot (m, rad; all >= 0).

    forward, backward: along the support sole's heading. outward, inward: across it,
    beyond / short of the nominal foot separation. turn_out, turn_in: swing yaw relative to
    the support yaw, away from / towards the body (mirrored for the right foot).
    """

    forward: float
    backward: float
    outward: float
    inward: float
    turn_out: float
    turn_in: float


@dataclass(frozen=True, slots=True)
class WalkingParameters:
    """A validated ``walking:`` section (see the module docstring for the fields).

    sole: ZMP support rectangle (length along the foot, width), m. foot_size: the physical
    sole plate (the larger of the feet's ``size``), m, for footstep collision tests.
    foot_separation, sole_forward: the stance's sole centres, at (sole_forward,
    +-foot_separation/2) in the base frame, m. single_support, double_support: s.
    swing_height, com_height: m. stepping_footprint: the rectangle (length, width; m) bounding
    the legs while walking, or None (the robot's walking footprint does).
    """

    sole: tuple[float, float]
    foot_size: tuple[float, float]
    foot_separation: float
    sole_forward: float
    limits: StepLimits
    single_support: float
    double_support: float
    swing_height: float
    com_height: float
    stepping_footprint: tuple[float, float] | None = None

    @property
    def step_duration(self) -> float:
        """Time (s) from one landing to the next: one double plus one single support."""
        return self.single_support + self.double_support


def parse_walking(check: _Checker, value: Any,
                  foot_sizes: Iterable[tuple[float, float]]) -> WalkingParameters:
    """Validate a ``walking:`` mapping; ``foot_sizes`` are the feet's ``size`` (m).

    Raises the reader's :class:`~envmanip_tamp.errors.InputError` on the first problem.
    """
    data = check.mapping(value, "walking", required=_FIELDS, optional=("stepping_footprint",))
    sole = check.vector(data["sole"], "walking.sole", 2, positive=True)
    sizes = list(foot_sizes)
    plate = (max(s[0] for s in sizes), max(s[1] for s in sizes))
    smallest = (min(s[0] for s in sizes), min(s[1] for s in sizes))
    if sole[0] > smallest[0] or sole[1] > smallest[1]:
        raise check.error("walking.sole", f"{list(sole)} is larger than a foot's size",
                          expected=f"at most {list(smallest)} (feet.*.size)")
    separation = check.number(data["foot_separation"], "walking.foot_separation", positive=True)
    if separation < plate[1]:
        raise check.error("walking.foot_separation",
                          f"{separation:g} m would make the soles overlap in a stance",
                          expected=f"at least the sole width {plate[1]:g} m")
    forward = check.number(data["sole_forward"], "walking.sole_forward")
    raw_limits = check.mapping(data["step_limits"], "walking.step_limits",
                               required=STEP_LIMIT_FIELDS)
    limits = {}
    for name in STEP_LIMIT_FIELDS:
        field = f"walking.step_limits.{name}"
        limit = check.number(raw_limits[name], field)
        if limit < 0.0:
            raise check.error(field, f"{limit:g} is negative", expected="a number >= 0")
        limits[name] = limit
    if limits["forward"] <= 0.0:
        raise check.error("walking.step_limits.forward", "a robot that cannot step forward",
                          expected="a number > 0")
    if limits["inward"] > separation - plate[1] + 1e-9:
        raise check.error("walking.step_limits.inward",
                          f"{limits['inward']:g} m inward would make the soles overlap",
                          expected=f"at most foot_separation - sole width = "
                                   f"{separation - plate[1]:g} m")
    return WalkingParameters(
        sole=(sole[0], sole[1]),
        foot_size=plate,
        foot_separation=separation,
        sole_forward=forward,
        limits=StepLimits(**limits),
        single_support=check.number(data["single_support"], "walking.single_support",
                                    positive=True),
        double_support=check.number(data["double_support"], "walking.double_support",
                                    positive=True),
        swing_height=check.number(data["swing_height"], "walking.swing_height", positive=True),
        com_height=check.number(data["com_height"], "walking.com_height", positive=True),
        stepping_footprint=(None if "stepping_footprint" not in data else
                            tuple(check.vector(data["stepping_footprint"], "walking.stepping_footprint", 2,
                                               positive=True))),
    )
