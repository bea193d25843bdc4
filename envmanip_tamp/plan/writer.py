"""Writing the plan file (`docs/contract.md` section 3) byte-stably.

Writing is deterministic: keys in the contract's order, every float rounded to
`DECIMALS` decimals and printed by Python's shortest round-trip ``repr`` (``-0.0``
printed as ``0.0``), two-space indentation with lists of numbers kept on one line.
So the same plan gives the same bytes, apart from the timing in ``metrics``.
The file is read back by `envmanip_tamp.plan.reader`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from envmanip_tamp.atomic import write_atomic
from envmanip_tamp.plan.model import (
    WALK_BOUND_KEYS,
    DisplaceStep,
    GraspStep,
    Plan,
    PushStep,
    ReleaseStep,
    Step,
    WalkStep,
)

DECIMALS = 6
"""Floats are written rounded to this many decimals (1 um, 1 urad)."""


def _number(value: float) -> float:
    rounded = round(float(value), DECIMALS)
    return 0.0 if rounded == 0.0 else rounded


def _points(points: tuple[tuple[float, ...], ...]) -> list[list[float]]:
    return [[_number(v) for v in p] for p in points]


def _walking_to_dict(step: WalkStep | DisplaceStep) -> dict[str, Any]:
    """The step's walking fields (`docs/contract.md` section 3b) in the contract's order, its
    trajectory among them; only the trajectory (if any) for a step without walking."""
    walking = step.walking
    if walking is None:
        return {"trajectory": _points(step.trajectory)} if step.trajectory else {}
    return {
        "footsteps": [{"side": f.side, "pose": [_number(v) for v in f.pose], "t": _number(f.t)}
                      for f in walking.footsteps],
        "zmp": _points(walking.zmp),
        "com": _points(walking.com),
        "trajectory": _points(step.trajectory),
        "dt": _number(walking.dt),
    }


def _step_to_dict(step: Step) -> dict[str, Any]:
    out: dict[str, Any] = {"action": step.action, "pddl": step.pddl}
    if isinstance(step, WalkStep):
        out["path"] = _points(step.path)
        out.update(_walking_to_dict(step))
    elif isinstance(step, GraspStep):
        out["object"] = step.object
        out["stance"] = [_number(v) for v in step.stance]
        out["trajectory"] = _points(step.trajectory)
    elif isinstance(step, (DisplaceStep, PushStep)):
        out["object"] = step.object
        out["from"] = [_number(v) for v in step.from_pose]
        out["to"] = [_number(v) for v in step.to_pose]
        out["path"] = _points(step.path)
        out["object_path"] = _points(step.object_path)
        if isinstance(step, DisplaceStep):
            out.update(_walking_to_dict(step))
    elif isinstance(step, ReleaseStep):
        out["object"] = step.object
        out["trajectory"] = _points(step.trajectory)
    else:  # pragma: no cover - Plan only holds the step types above
        raise TypeError(f"not a plan step: {type(step).__name__}")
    return out


def _optional_number(value: float | None) -> float | None:
    return None if value is None else _number(value)


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """The plan as JSON-ready values, keys in the contract's order, floats rounded.

    A plan that is not solved has no ``steps`` key.
    """
    m = plan.metrics
    out: dict[str, Any] = {
        "format": plan.format,
        "status": plan.status,
        "reason": plan.reason,
        "scene": plan.scene,
        "domain": plan.domain,
        "strategy": plan.strategy,
        "cost": plan.cost,
        "seed": plan.seed,
        "displaced": list(plan.displaced),
        "metrics": {
            "cost": _optional_number(m.cost),
            "walk_distance": _optional_number(m.walk_distance),
            "workload": _optional_number(m.workload),
            "planning_time_s": _number(m.planning_time_s),
            "sampler_calls": dict(m.sampler_calls),
        },
        "joint_names": list(plan.joint_names),
    }
    if plan.walking is not None:  # absent without walking patterns (section 3b)
        w = plan.walking
        out["walking"] = {"sole": [_number(v) for v in w.sole], "dt": _number(w.dt),
                          "com_height": _number(w.com_height)}
    if m.sampler_successes:  # absent when not recorded, so older plans write back unchanged
        out["metrics"]["sampler_successes"] = dict(m.sampler_successes)
    if any(getattr(m, key) is not None for key in WALK_BOUND_KEYS):  # likewise
        out["metrics"].update({key: _optional_number(getattr(m, key)) for key in WALK_BOUND_KEYS})
    if m.footsteps is not None or m.execution_time_s is not None:  # with walking patterns only
        out["metrics"].update({"footsteps": m.footsteps, "execution_time_s": _optional_number(m.execution_time_s)})
    if plan.solved:
        out["steps"] = [_step_to_dict(s) for s in plan.steps]
    return out


def _is_scalar(value: Any) -> bool:
    return value is None or isinstance(value, (str, int, float, bool))


def _emit(value: Any, depth: int) -> str:
    pad = "  " * (depth + 1)
    end = "  " * depth
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{pad}{json.dumps(str(k))}: {_emit(v, depth + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + end + "}"
    if isinstance(value, list):
        if all(_is_scalar(v) for v in value):
            return "[" + ", ".join(_emit(v, depth + 1) for v in value) + "]"
        return "[\n" + ",\n".join(pad + _emit(v, depth + 1) for v in value) + "\n" + end + "]"
    if isinstance(value, float):
        return repr(value)
    return json.dumps(value, allow_nan=False)


def plan_to_json(plan: Plan) -> str:
    """The plan file's text (ends with a newline); the same plan gives the same text."""
    return _emit(plan_to_dict(plan), 0) + "\n"


def write_plan(plan: Plan, path: Path | str) -> None:
    """Write the plan file atomically (a reader never sees half a plan)."""
    write_atomic(Path(path), plan_to_json(plan))
