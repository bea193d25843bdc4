"""Joint continuity of a replay: inside a step's trajectory, consecutive joint vectors differ
by at most the planner's motion resolution; across steps, a step's first posture is the
last posture of the step before it that has a trajectory.

The planner (`envmanip_tamp.samplers.whole_body_motion`, `envmanip_tamp.samplers.motion_phases`)
densifies every whole-body motion so that no joint moves more than
`~envmanip_tamp.samplers.whole_body_motion.MAX_STEP_RAD` between neighbours: that is
`MAX_JOINT_STEP`. Walk and push steps carry no trajectory: the posture carries over them.
Units: rad (m for a prismatic joint).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from envmanip_tamp.samplers.whole_body_motion import MAX_STEP_RAD
from envmanip_tamp.validation.base import Violation

__all__ = ["JOINT_JUMP_TOLERANCE", "JOINT_STEP_TOLERANCE", "MAX_JOINT_STEP", "between_steps",
           "inside_step"]

MAX_JOINT_STEP = MAX_STEP_RAD
"""The largest change (rad) of any joint between consecutive vectors of a trajectory: the
resolution the planner's whole-body motions guarantee."""
JOINT_STEP_TOLERANCE = 2e-6
"""Slack (rad) on `MAX_JOINT_STEP`: plan files round each value to 1e-6."""
JOINT_JUMP_TOLERANCE = 1e-6
"""How far (rad) a step's first posture may be from the last one before it, joint by joint."""


def _jump(a: np.ndarray, b: np.ndarray) -> tuple[int, float]:
    """The joint that changes most from ``a`` to ``b``, and by how much."""
    delta = np.abs(b - a)
    j = int(np.argmax(delta))
    return j, float(delta[j])


def inside_step(i: int, trajectory: Sequence[Sequence[float]], names: Sequence[str]
                ) -> Violation | None:
    """[``joint_continuity``] no joint moves more than `MAX_JOINT_STEP` between two
    consecutive vectors of the step's trajectory (vectors of the robot's length)."""
    rows = np.asarray(trajectory, dtype=float)
    for k in range(1, len(rows)):
        j, step = _jump(rows[k - 1], rows[k])
        if step > MAX_JOINT_STEP + JOINT_STEP_TOLERANCE:
            return Violation(i, "joint_continuity", f"vectors {k - 1} -> {k}: {names[j]} moves "
                             f"{step:.4f} rad, at most {MAX_JOINT_STEP:.3f} rad between neighbours")
    return None


def between_steps(i: int, first: Sequence[float], previous: tuple[int, Sequence[float]] | None,
                  names: Sequence[str]) -> Violation | None:
    """[``joint_jump_between_steps``] the step's first vector ``first`` is the last vector of
    the previous step with a trajectory (``previous``: its index and that vector; None when
    there is none), within `JOINT_JUMP_TOLERANCE`. Vectors of another length than the robot's
    are left to the ``trajectory`` check."""
    if previous is None:
        return None
    k, last = previous
    a, b = np.asarray(last, dtype=float), np.asarray(first, dtype=float)
    if a.shape != b.shape or a.shape != (len(names),):
        return None
    j, step = _jump(a, b)
    if step > JOINT_JUMP_TOLERANCE + 1e-12:
        return Violation(i, "joint_jump_between_steps", f"{names[j]} jumps {step:.4f} rad from "
                         f"the last posture of step {k} to the first of this one")
    return None
