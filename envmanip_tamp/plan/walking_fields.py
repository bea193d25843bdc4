"""The walking fields of a plan (`docs/contract.md` section 3b): footsteps, ZMP, CoM, period.

A plan made with walking patterns (``envmanip solve --walking pattern``, the default) has a
top-level :class:`WalkingSummary` and, on every ``walk`` and ``displace`` step, a
:class:`StepWalking`; the step's ``trajectory`` then holds its whole-body joint vectors
every ``dt``. A plan made with ``--walking none`` (and every plan written before walking
existed) has neither. Values are immutable tuples of floats, checked when built (a wrong
value is a bug of the code that built it: `ValueError`).

Units: m, rad, s. Times are seconds from the start of the step.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

SIDES = ("left", "right")
"""The feet, as a footstep's ``side`` names them."""


def _finite(values: Iterable[float], length: int, what: str) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    if len(out) != length:
        raise ValueError(f"{what}: expected {length} values, got {len(out)}")
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{what}: non-finite value in {out}")
    return out


def _rows(rows: Iterable[Iterable[float]], length: int, what: str) -> tuple[tuple[float, ...], ...]:
    return tuple(_finite(row, length, f"{what}[{k}]") for k, row in enumerate(rows))


@dataclass(frozen=True, slots=True)
class FootstepRecord:
    """One footstep as the plan stores it: the ``side`` of the foot, the floor ``pose`` of
    its sole centre ``[x, y, yaw]`` (m, m, rad) and the time ``t`` (s from the step's start)
    at which it lands."""

    side: str
    pose: tuple[float, float, float]
    t: float

    def __post_init__(self) -> None:
        if self.side not in SIDES:
            raise ValueError(f"footstep side: expected 'left' or 'right', got {self.side!r}")
        object.__setattr__(self, "pose", _finite(self.pose, 3, "footstep pose"))
        t = float(self.t)
        if not math.isfinite(t) or t < 0.0:
            raise ValueError(f"footstep t: expected seconds >= 0, got {self.t!r}")
        object.__setattr__(self, "t", t)


@dataclass(frozen=True, slots=True)
class StepWalking:
    """The walking pattern of one ``walk`` or ``displace`` step.

    Attributes:
        dt: the sampling period (s) of ``zmp``, ``com`` and the step's trajectory.
        footsteps: in landing order; the feet before the first one are the previous
            stance's, the step ends with both feet on its last two.
        zmp: rows ``[t, x, y]`` every ``dt`` (s, m): the zero-moment point.
        com: rows ``[t, x, y, z]`` every ``dt`` (s, m): the robot's centre of mass.
    """

    dt: float
    footsteps: tuple[FootstepRecord, ...]
    zmp: tuple[tuple[float, float, float], ...]
    com: tuple[tuple[float, float, float, float], ...]

    def __post_init__(self) -> None:
        dt = float(self.dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"walking dt: expected seconds > 0, got {self.dt!r}")
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "footsteps", tuple(
            s if isinstance(s, FootstepRecord) else FootstepRecord(*s) for s in self.footsteps))
        object.__setattr__(self, "zmp", _rows(self.zmp, 3, "zmp"))
        object.__setattr__(self, "com", _rows(self.com, 4, "com"))
        if len(self.zmp) != len(self.com):
            raise ValueError(f"walking: {len(self.zmp)} zmp rows but {len(self.com)} com rows")

    @property
    def duration(self) -> float:
        """The step's walking time (s): the time of its last row."""
        return self.com[-1][0] if self.com else 0.0


@dataclass(frozen=True, slots=True)
class WalkingSummary:
    """The plan's top-level ``walking``: the ``sole`` rectangle (length along the foot,
    width; m), the sampling period ``dt`` (s) and the CoM height of the walking posture
    ``com_height`` (m)."""

    sole: tuple[float, float]
    dt: float
    com_height: float

    def __post_init__(self) -> None:
        sole = _finite(self.sole, 2, "walking.sole")
        if min(sole) <= 0.0:
            raise ValueError(f"walking.sole: expected lengths > 0, got {sole}")
        object.__setattr__(self, "sole", sole)
        for name in ("dt", "com_height"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"walking.{name}: expected a number > 0, got {value!r}")
            object.__setattr__(self, name, value)


MANIPULATION_JOINT_SPEED = 0.5
"""The robot's nominal joint speed (rad/s) for manipulation motions in ``execution_time_s``:
each reach and release motion takes its largest joint change between consecutive vectors
at this speed, summed. HRP-2's joints move at up to a few rad/s; 0.5 rad/s is a calm pace."""


def motion_time(trajectory: Sequence[Sequence[float]]) -> float:
    """The time (s) a whole-body motion takes at `MANIPULATION_JOINT_SPEED`: its largest
    joint change between consecutive vectors, summed, over the speed."""
    total = 0.0
    for a, b in itertools.pairwise(trajectory):
        total += max((abs(float(y) - float(x)) for x, y in zip(a, b, strict=True)), default=0.0)
    return total / MANIPULATION_JOINT_SPEED
