"""Reading the plan file (`docs/contract.md` section 3) back, validated.

Reading checks the structure the contract promises (format, status, fields of every
step, waypoints ``[x, y, theta]`` of finite numbers, joint vectors as long as
``joint_names``, ``displaced`` agreeing with the displace steps, object paths running
from ``from`` to ``to``) and reports every problem as ``FILE[:LINE]: field: what
(expected ...)``. Whether the plan is *feasible* in a scene (collisions, balance,
continuity of the base path, the goal reached) is the validator's business
(`envmanip_tamp.validation`). The file is written by `envmanip_tamp.plan.writer`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from envmanip_tamp.errors import InputError, InputProblem
from envmanip_tamp.plan.model import (
    PLAN_FORMAT,
    PLAN_KEYS,
    STATUSES,
    WALK_BOUND_KEYS,
    WALKING_METRIC_KEYS,
    DisplaceStep,
    GraspStep,
    Metrics,
    Plan,
    PushStep,
    ReleaseStep,
    Step,
    WalkStep,
    displaced_objects,
)
from envmanip_tamp.plan.walking_fields import SIDES, FootstepRecord, StepWalking, WalkingSummary
from envmanip_tamp.world.shapes import wrap_angle
from envmanip_tamp.world.yamlio import NAME_PATTERN, FieldReader, describe, is_finite_number

ENDPOINT_TOLERANCE = 1e-6
"""How far (m, rad) an ``object_path`` may start from ``from`` or end from ``to``."""
WAYPOINT = "[x, y, theta] of 3 finite numbers"


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _numbers(
    r: FieldReader, key: str, value: Any, length: int | None, expected: str
) -> tuple[float, ...] | None:
    """A list of finite numbers (of ``length`` if given), or None after a problem."""
    if not isinstance(value, list):
        r.add(key, f"not a list: {describe(value)}", expected)
        return None
    if length is not None and len(value) != length:
        r.add(key, f"wrong length {len(value)}", expected)
        return None
    for v in value:
        if not _is_number(v):
            r.add(key, f"not a number: {describe(v)}", expected)
            return None
        if not is_finite_number(v):
            r.add(key, f"non-finite number {describe(v)}", expected)
            return None
    return tuple(float(v) for v in value)


def _list(r: FieldReader, key: str, expected: str) -> list | None:
    if key not in r.data:
        r.add(None, f"missing field '{key}'", expected)
        return None
    value = r.data[key]
    if not isinstance(value, list):
        r.add(key, f"not a list: {describe(value)}", expected)
        return None
    return value


def _waypoint(r: FieldReader, key: str) -> tuple[float, float, float] | None:
    if key not in r.data:
        r.add(None, f"missing field '{key}'", WAYPOINT)
        return None
    return _numbers(r, key, r.data[key], 3, WAYPOINT)  # type: ignore[return-value]


def _path(r: FieldReader, key: str) -> tuple[tuple[float, float, float], ...] | None:
    items = _list(r, key, f"a list of waypoints {WAYPOINT}")
    if items is None:
        return None
    if not items:
        r.add(key, "empty path", f"at least one waypoint {WAYPOINT}")
        return None
    out = []
    for j, item in enumerate(items):
        point = _numbers(r, f"{key}[{j}]", item, 3, WAYPOINT)
        if point is None:
            return None  # the first bad waypoint is reported; the rest would repeat it
        out.append(point)
    return tuple(out)  # type: ignore[return-value]


def _trajectory(r: FieldReader, key: str, n_joints: int | None) -> tuple[tuple[float, ...], ...] | None:
    vector = (
        f"a joint vector of {n_joints} finite numbers, one per joint name"
        if n_joints is not None
        else "a joint vector of finite numbers"
    )
    items = _list(r, key, f"a list of joint vectors, each {vector}")
    if items is None:
        return None
    out = []
    length = n_joints  # without joint names, every vector as long as the first
    for j, item in enumerate(items):
        q = _numbers(r, f"{key}[{j}]", item, length,
                     vector if length is None or n_joints is not None
                     else f"a joint vector of {length} finite numbers, as long as the first")
        if q is None:
            return None
        length = len(q)
        out.append(q)
    return tuple(out)


def _name(r: FieldReader, key: str) -> str | None:
    return r.string(key, pattern=NAME_PATTERN)


def _label(r: FieldReader, key: str) -> str | None:
    """A non-empty string."""
    value = r.string(key)
    if value is not None and not value.strip():
        r.add(key, "empty string", "a non-empty string")
        return None
    return value


def _close(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    return (
        abs(a[0] - b[0]) <= ENDPOINT_TOLERANCE
        and abs(a[1] - b[1]) <= ENDPOINT_TOLERANCE
        and abs(wrap_angle(a[2] - b[2])) <= ENDPOINT_TOLERANCE
    )


WALKING_STEP_KEYS = ("footsteps", "zmp", "com", "trajectory", "dt")
"""The walking fields of a walk or displace step (`docs/contract.md` section 3b)."""
_MISSING = object()


def _rows(r: FieldReader, key: str, width: int, expected: str) -> tuple[tuple[float, ...], ...] | None:
    items = _list(r, key, f"a list of rows {expected}")
    if items is None:
        return None
    out = []
    for j, item in enumerate(items):
        row = _numbers(r, f"{key}[{j}]", item, width, expected)
        if row is None:
            return None
        out.append(row)
    return tuple(out)


def _footsteps(r: FieldReader) -> tuple[FootstepRecord, ...] | None:
    expected = "{side: left|right, pose: [x, y, yaw], t: seconds >= 0}"
    items = _list(r, "footsteps", f"a list of footsteps {expected}")
    if items is None:
        return None
    out = []
    for j, item in enumerate(items):
        key = f"footsteps[{j}]"
        if not isinstance(item, dict) or set(item) != {"side", "pose", "t"}:
            r.add(key, f"not a footstep: {describe(item)}", expected)
            return None
        side, t = item["side"], item["t"]
        if side not in SIDES:
            r.add(f"{key}.side", f"unknown side {describe(side)}", "'left' or 'right'")
            return None
        pose = _numbers(r, f"{key}.pose", item["pose"], 3, "[x, y, yaw] of 3 finite numbers")
        if pose is None:
            return None
        if not _is_number(t) or not is_finite_number(t) or t < 0:
            r.add(f"{key}.t", f"not a time: {describe(t)}", "seconds >= 0")
            return None
        out.append(FootstepRecord(side, pose, float(t)))  # type: ignore[arg-type]
    return tuple(out)


def _walking_fields(r: FieldReader, n_joints: int | None, *, trajectory_required: bool):
    """The step's trajectory and walking fields: ``(trajectory, walking)``, walking None for
    a step without them; ``_MISSING`` after a problem. A step has all of them or none but
    the trajectory."""
    present = [k for k in ("footsteps", "zmp", "com", "dt") if k in r.data]
    trajectory: object = ()
    if "trajectory" in r.data or trajectory_required or present:
        trajectory = _trajectory(r, "trajectory", n_joints)
    if not present:
        return (_MISSING, None) if trajectory is None else (trajectory, None)
    missing = [k for k in ("footsteps", "zmp", "com", "dt") if k not in r.data]
    if missing:
        r.add(None, f"missing walking field(s) {', '.join(repr(k) for k in missing)}",
              "all of footsteps, zmp, com, trajectory and dt, or none of them")
        return _MISSING, None
    footsteps = _footsteps(r)
    zmp = _rows(r, "zmp", 3, "[t, x, y] of 3 finite numbers")
    com = _rows(r, "com", 4, "[t, x, y, z] of 4 finite numbers")
    dt = r.number("dt", positive=True)
    if None in (footsteps, zmp, com, dt, trajectory):
        return _MISSING, None
    ok = True
    if len(zmp) != len(com):  # type: ignore[arg-type]
        r.add("zmp", f"{len(zmp)} rows but {len(com)} com rows", "one zmp and one com row every dt")  # type: ignore[arg-type]
        ok = False
    if len(trajectory) != len(com):  # type: ignore[arg-type]
        r.add("trajectory", f"{len(trajectory)} joint vectors but {len(com)} com rows",  # type: ignore[arg-type]
              "one joint vector every dt")
        ok = False
    if not ok:
        return _MISSING, None
    return trajectory, StepWalking(dt, footsteps, zmp, com)  # type: ignore[arg-type]


def _read_walk(r: FieldReader, n_joints: int | None) -> Step | None:
    r.check_keys((), ["action", "pddl", "path", *WALKING_STEP_KEYS])
    pddl, path = _label(r, "pddl"), _path(r, "path")
    trajectory, walking = _walking_fields(r, n_joints, trajectory_required=False)
    if pddl is None or path is None or trajectory is _MISSING:
        return None
    return WalkStep(pddl, path, trajectory, walking)  # type: ignore[arg-type]


def _read_grasp(r: FieldReader, n_joints: int | None) -> Step | None:
    r.check_keys((), ["action", "pddl", "object", "stance", "trajectory"])
    pddl, obj = _label(r, "pddl"), _name(r, "object")
    stance, trajectory = _waypoint(r, "stance"), _trajectory(r, "trajectory", n_joints)
    if None in (pddl, obj, stance, trajectory):
        return None
    return GraspStep(pddl, obj, stance, trajectory)  # type: ignore[arg-type]


def _read_displace(r: FieldReader, n_joints: int | None) -> Step | None:
    r.check_keys((), ["action", "pddl", "object", "from", "to", "path", "object_path", *WALKING_STEP_KEYS])
    pddl, obj = _label(r, "pddl"), _name(r, "object")
    start, end = _waypoint(r, "from"), _waypoint(r, "to")
    path, object_path = _path(r, "path"), _path(r, "object_path")
    trajectory, walking = _walking_fields(r, n_joints, trajectory_required=True)
    if trajectory is _MISSING:
        trajectory = None
    if object_path is not None and start is not None and not _close(object_path[0], start):
        r.add(
            "object_path",
            f"begins at {list(object_path[0])}, not at 'from' {list(start)}",
            "an object path from 'from' to 'to'",
        )
    if object_path is not None and end is not None and not _close(object_path[-1], end):
        r.add(
            "object_path",
            f"ends at {list(object_path[-1])}, not at 'to' {list(end)}",
            "an object path from 'from' to 'to'",
        )
    if None in (pddl, obj, start, end, path, object_path, trajectory):
        return None
    return DisplaceStep(pddl, obj, start, end, path, object_path, trajectory, walking)  # type: ignore[arg-type]


def _read_release(r: FieldReader, n_joints: int | None) -> Step | None:
    r.check_keys((), ["action", "pddl", "object", "trajectory"])
    pddl, obj = _label(r, "pddl"), _name(r, "object")
    trajectory = _trajectory(r, "trajectory", n_joints)
    if None in (pddl, obj, trajectory):
        return None
    return ReleaseStep(pddl, obj, trajectory)  # type: ignore[arg-type]


def _read_push(r: FieldReader, n_joints: int | None) -> Step | None:
    r.check_keys((), ["action", "pddl", "object", "from", "to", "path", "object_path"])
    pddl, obj = _label(r, "pddl"), _name(r, "object")
    start, end = _waypoint(r, "from"), _waypoint(r, "to")
    path, object_path = _path(r, "path"), _path(r, "object_path")
    for index, pose, key in ((0, start, "from"), (-1, end, "to")):
        if object_path is not None and pose is not None and not _close(object_path[index], pose):
            r.add("object_path", f"{'begins' if index == 0 else 'ends'} at {list(object_path[index])}, "
                  f"not at '{key}' {list(pose)}", "an object path from 'from' to 'to'")
    if None in (pddl, obj, start, end, path, object_path):
        return None
    return PushStep(pddl, obj, start, end, path, object_path)  # type: ignore[arg-type]


_STEP_READERS: Mapping[str, Callable[[FieldReader, int | None], Step | None]] = {
    WalkStep.action: _read_walk,
    GraspStep.action: _read_grasp,
    DisplaceStep.action: _read_displace,
    ReleaseStep.action: _read_release,
    PushStep.action: _read_push,
}


def _read_steps(reader: FieldReader, n_joints: int | None) -> list[Step] | None:
    items = _list(reader, "steps", "a list of steps")
    if items is None:
        return None
    steps: list[Step] = []
    ok = True
    for i, item in enumerate(items):
        r = reader.child("steps", item, i)
        action = r.string("action", choices=tuple(_STEP_READERS)) if isinstance(item, dict) else None
        if action is None:
            ok = False
            continue
        r.prefix = f"steps[{i}] ({action})"
        step = _STEP_READERS[action](r, n_joints)
        if step is None:
            ok = False
        else:
            steps.append(step)
    return steps if ok else None


def _read_metrics(reader: FieldReader, solved: bool) -> Metrics | None:
    data = reader.mapping("metrics")
    if data is None:
        return None
    r = reader.child("metrics", data)
    r.check_keys((), ["cost", "walk_distance", "workload", "planning_time_s", "sampler_calls",
                      "sampler_successes", *WALK_BOUND_KEYS, *WALKING_METRIC_KEYS])
    values: dict[str, float | None] = {}
    ok = True
    for key in ("cost", "walk_distance", "workload"):
        if r.data.get(key, 0.0) is None:
            if solved:
                r.add(key, "null in a solved plan", "a finite number >= 0")
                ok = False
            values[key] = None
            continue
        values[key] = r.number(key, minimum=0.0)
        ok = ok and values[key] is not None
    time = r.number("planning_time_s", minimum=0.0)
    calls_data = r.mapping("sampler_calls")
    calls: dict[str, int] = {}
    if calls_data is not None:
        for name, count in calls_data.items():
            if isinstance(count, bool) or not isinstance(count, int) or count < 0:
                r.add(f"sampler_calls.{name}", f"not a count: {describe(count)}", "an integer >= 0")
                ok = False
            else:
                calls[str(name)] = count
    successes = _read_successes(r, calls) if "sampler_successes" in r.data else {}
    walks: dict[str, float | None] = {}
    for key in WALK_BOUND_KEYS:  # optional; null (or absent): not recorded, or no ratio
        if r.data.get(key) is None:
            walks[key] = None
            continue
        walks[key] = r.number(key, minimum=0.0) if key == "walk_bound" else r.number(key, positive=True)
        ok = ok and walks[key] is not None
    footsteps = r.data.get("footsteps")
    if footsteps is not None and (isinstance(footsteps, bool) or not isinstance(footsteps, int) or footsteps < 0):
        r.add("footsteps", f"not a count: {describe(footsteps)}", "an integer >= 0")
        ok = False
    execution = None if r.data.get("execution_time_s") is None else r.number("execution_time_s", minimum=0.0)
    ok = ok and (execution is not None or r.data.get("execution_time_s") is None)
    if not ok or time is None or calls_data is None or successes is None:
        return None
    return Metrics(
        cost=values["cost"],
        walk_distance=values["walk_distance"],
        workload=values["workload"],
        planning_time_s=time,
        sampler_calls=calls,
        sampler_successes=successes,
        **walks,
        footsteps=footsteps,
        execution_time_s=execution,
    )


def _read_successes(r: FieldReader, calls: dict[str, int]) -> dict[str, int] | None:
    """The optional ``metrics.sampler_successes``: per sampler, a count of at most its calls."""
    data = r.mapping("sampler_successes")
    if data is None:
        return None
    out: dict[str, int] = {}
    ok = True
    for name, count in data.items():
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            r.add(f"sampler_successes.{name}", f"not a count: {describe(count)}", "an integer >= 0")
            ok = False
        elif count > calls.get(str(name), 0):
            r.add(f"sampler_successes.{name}", f"{count} successes but {calls.get(str(name), 0)} calls",
                  "at most as many successes as sampler_calls")
            ok = False
        else:
            out[str(name)] = count
    return out if ok else None


def _read_strings(reader: FieldReader, key: str, *, names: bool, unique: bool) -> tuple[str, ...] | None:
    expected = "a list of names" if names else "a list of non-empty strings"
    items = _list(reader, key, expected)
    if items is None:
        return None
    for j, item in enumerate(items):
        bad = not isinstance(item, str) or not item or (names and not NAME_PATTERN.match(item))
        if bad:
            reader.add(f"{key}[{j}]", f"invalid entry {describe(item)}", expected)
            return None
    if unique and len(set(items)) != len(items):
        dupes = sorted({s for s in items if items.count(s) > 1})
        reader.add(key, f"duplicate entries {dupes}", "unique entries")
        return None
    return tuple(items)


def _parse_json(text: str, source: str) -> Any:
    duplicates: list[str] = []

    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in items:
            if key in out:
                duplicates.append(key)
            out[key] = value
        return out

    try:
        data = json.loads(text, object_pairs_hook=pairs)
    except json.JSONDecodeError as exc:
        raise InputError.at(
            source,
            f"JSON syntax error: {exc.msg} (column {exc.colno})",
            line=exc.lineno,
            expected="a JSON plan file",
        ) from None
    except RecursionError:
        raise InputError.at(source, "JSON nested too deeply to read", expected="a JSON plan file") from None
    if duplicates:
        raise InputError(
            [
                InputProblem(source, f"duplicate key '{k}'", expected="each key once per object")
                for k in sorted(set(duplicates))
            ]
        )
    return data


def _check_format(reader: FieldReader) -> None:
    """The ``format`` field; a file of another format is rejected before its other fields
    (they would only add noise)."""
    fmt = reader.string("format")
    if fmt is not None and fmt != PLAN_FORMAT:
        reader.add("format", f"unknown format '{fmt}'", PLAN_FORMAT)
    if fmt != PLAN_FORMAT:
        reader.raise_if_problems()


def _read_reason(reader: FieldReader, status: str | None) -> Any:
    """The ``reason`` field: null for a solved plan, else a non-empty string."""
    reason = reader.data.get("reason")
    if "reason" not in reader.data:
        reader.add(None, "missing field 'reason'", "null, or a string saying why there is no plan")
    elif status == "solved" and reason is not None:
        reader.add("reason", f"a solved plan has no reason, found {describe(reason)}", "null")
    elif status in STATUSES and status != "solved" and (not isinstance(reason, str) or not reason.strip()):
        reader.add(
            "reason",
            f"a {status} plan needs a reason, found {describe(reason)}",
            "a non-empty string saying why there is no plan",
        )
    return reason


def _read_seed(reader: FieldReader) -> Any:
    """The ``seed`` field: an integer."""
    seed = reader.data.get("seed")
    if "seed" not in reader.data:
        reader.add(None, "missing field 'seed'", "an integer")
    elif isinstance(seed, bool) or not isinstance(seed, int):
        reader.add("seed", f"not an integer: {describe(seed)}", "an integer")
    return seed


def _read_plan_steps(reader: FieldReader, status: str | None, n_joints: int | None,
                     displaced: tuple[str, ...] | None) -> list[Step] | None:
    """The steps of a solved plan (none for another status), and ``displaced`` checked
    against them."""
    solved = status == "solved"
    steps: list[Step] | None = []
    if solved:
        steps = _read_steps(reader, n_joints)
    elif status is not None and reader.data.get("steps"):
        reader.add("steps", f"a {status} plan has no steps", "no 'steps' (or an empty list)")
    if solved and steps is not None and displaced is not None:
        moved = displaced_objects(steps)
        if list(displaced) != moved:
            reader.add(
                "displaced",
                f"{list(displaced)} differs from the objects of the displace steps {moved}",
                "each displaced object once per displace or push step, in order",
            )
    elif status is not None and not solved and displaced:
        reader.add("displaced", f"a {status} plan displaces nothing, found {list(displaced)}", "[]")
    return steps


def _read_walking(reader: FieldReader) -> WalkingSummary | None:
    """The optional top-level ``walking``: ``sole`` [length, width], ``dt``, ``com_height``."""
    data = reader.mapping("walking")
    if data is None:
        return None
    r = reader.child("walking", data)
    r.check_keys(("sole", "dt", "com_height"), ())
    sole = _numbers(r, "sole", data.get("sole"), 2, "[length, width] of 2 numbers > 0 (m)") \
        if "sole" in data else None
    if sole is not None and min(sole) <= 0.0:
        r.add("sole", f"non-positive size {list(sole)}", "[length, width] of 2 numbers > 0 (m)")
        sole = None
    dt, height = r.number("dt", positive=True), r.number("com_height", positive=True)
    if sole is None or dt is None or height is None:
        return None
    return WalkingSummary(sole, dt, height)  # type: ignore[arg-type]


def plan_from_json(text: str, source: str | Path = "<plan>") -> Plan:
    """Parse and validate a plan file's text; ``source`` names it in messages.

    Raises:
        InputError: listing every problem found.
    """
    source = str(source)
    data = _parse_json(text, source)
    reader = FieldReader(Path(source), data)
    if reader.problems:
        reader.raise_if_problems()
    _check_format(reader)
    reader.check_keys((), PLAN_KEYS)  # unknown keys; each accessor reports its missing field
    status = reader.string("status", choices=STATUSES)
    solved = status == "solved"
    reason = _read_reason(reader, status)
    scene = _name(reader, "scene")
    domain, strategy, cost = _label(reader, "domain"), _label(reader, "strategy"), _label(reader, "cost")
    seed = _read_seed(reader)
    displaced = _read_strings(reader, "displaced", names=True, unique=False)
    metrics = _read_metrics(reader, solved)
    joint_names = _read_strings(reader, "joint_names", names=False, unique=True)
    n_joints = len(joint_names) if joint_names is not None else None
    walking = _read_walking(reader) if "walking" in reader.data else None
    steps = _read_plan_steps(reader, status, n_joints, displaced)
    if steps and not reader.problems:
        with_fields = [s.walking is not None for s in steps if isinstance(s, (WalkStep, DisplaceStep))]
        if walking is None and any(with_fields):
            reader.add(None, "missing field 'walking'", "a top-level 'walking' in a plan whose steps have "
                       "walking fields")
        elif walking is not None and not all(with_fields):
            reader.add("walking", "some walk or displace steps have no walking fields",
                       "walking fields on every walk and displace step of a plan with 'walking'")
    reader.raise_if_problems()
    try:
        return Plan(
            status=status,
            reason=reason,
            scene=scene,
            domain=domain,  # type: ignore[arg-type]
            strategy=strategy,
            cost=cost,
            seed=seed,
            displaced=displaced,  # type: ignore[arg-type]
            metrics=metrics,
            joint_names=joint_names,
            walking=walking,
            steps=tuple(steps or ()),  # type: ignore[arg-type]
        )
    except ValueError as exc:  # a check above should have caught it first
        raise InputError.at(source, str(exc), expected="a plan as in the contract") from None


def read_plan(path: Path | str) -> Plan:
    """Read and validate a plan file.

    Raises:
        InputError: the file is missing, unreadable, not JSON, or not a valid plan
            (every problem listed, each naming its field).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError.at(path, "file not found", expected="a plan JSON file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError.at(path, f"cannot read file: {exc}", expected="a UTF-8 JSON plan file") from None
    return plan_from_json(text, path)
