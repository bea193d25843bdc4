"""The plan model (`docs/contract.md` section 3): what a planner returns and a plan file holds.

A plan is a sequence of steps, one per action of the symbolic plan (``walk``,
``grasp``, ``displace``, ``release``), each carrying its geometric payload: base
paths as ``(x, y, theta)`` waypoints (m, m, rad), object motions likewise, and
whole-body trajectories as joint vectors (rad or m per joint, in the plan's
``joint_names`` order).

Every value is immutable and made of plain Python numbers: whatever sequences (numpy
arrays included) a step is built from are converted to tuples of floats when it is
built, and checked for shape and finiteness. A wrong value here is a bug of the code
that built it, so it raises `ValueError`; bad plan *files* are reported by
`envmanip_tamp.plan.reader.read_plan` as `InputError`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType
from typing import ClassVar

from envmanip_tamp.plan.walking_fields import StepWalking, WalkingSummary

PLAN_FORMAT = "envmanip-plan/1"


class PlanStatus(StrEnum):
    """How a run ended. ``solved``: the plan has steps; ``unsolvable``: proved that none
    exists under the model (``reason`` states the proof); ``failed``: the strategy gave up
    without a proof (``reason`` says what it tried); ``timeout``: the time limit ran out first;
    ``interrupted``: the user stopped the run (Ctrl-C) first. Only a solved plan has steps;
    every other status needs a ``reason``. Members equal their strings (``"solved"``)."""

    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"
    FAILED = "failed"
    TIMEOUT = "timeout"
    INTERRUPTED = "interrupted"


STATUSES = tuple(status.value for status in PlanStatus)
"""The statuses' strings, in `PlanStatus` order."""
PLAN_KEYS = (
    "format",
    "status",
    "reason",
    "scene",
    "domain",
    "strategy",
    "cost",
    "seed",
    "displaced",
    "metrics",
    "joint_names",
    "walking",
    "steps",
)
"""The plan file's keys, in the order they are written."""
WALK_BOUND_KEYS = ("walk_bound", "walk_efficiency", "walk_efficiency_max")
"""Optional keys of ``metrics`` (`envmanip_tamp.plan.walk_bound`), written together when
recorded, each a number or null; plans written before them load without them."""
WALKING_METRIC_KEYS = ("footsteps", "execution_time_s")
"""Optional keys of ``metrics`` of a plan with walking patterns (`docs/contract.md` section 3b)."""

Waypoint = tuple[float, float, float]
BasePath = tuple[Waypoint, ...]
JointVector = tuple[float, ...]
Trajectory = tuple[JointVector, ...]


def as_waypoint(values: Iterable[float], what: str = "waypoint") -> Waypoint:
    """``[x, y, theta]`` (m, m, rad) as a tuple of three finite floats."""
    out = tuple(float(v) for v in values)
    if len(out) != 3:
        raise ValueError(f"{what}: expected [x, y, theta], got {len(out)} values")
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{what}: non-finite value in {out}")
    return out  # type: ignore[return-value]


def as_path(points: Iterable[Iterable[float]], what: str = "path") -> BasePath:
    """A sequence of ``[x, y, theta]`` waypoints as a tuple of waypoints (at least one)."""
    out = tuple(as_waypoint(p, f"{what}[{i}]") for i, p in enumerate(points))
    if not out:
        raise ValueError(f"{what}: a path needs at least one waypoint")
    return out


def as_trajectory(vectors: Iterable[Iterable[float]], what: str = "trajectory") -> Trajectory:
    """Joint vectors as a tuple of tuples of finite floats, all of the same length."""
    out = tuple(tuple(float(v) for v in q) for q in vectors)
    lengths = {len(q) for q in out}
    if len(lengths) > 1:
        raise ValueError(f"{what}: joint vectors of different lengths {sorted(lengths)}")
    for i, q in enumerate(out):
        if not all(math.isfinite(v) for v in q):
            raise ValueError(f"{what}[{i}]: non-finite joint value")
    return out


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


def _check_name(value: str, what: str) -> None:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{what}: expected a non-empty name, got {value!r}")


@dataclass(frozen=True, slots=True)
class WalkStep:
    """The robot walks along ``path`` (base waypoints, m/m/rad), hands free.

    Attributes:
        pddl: the ground action, e.g. ``(walk q0 q1)``.
        path: base waypoints; straight interpolation between consecutive ones.
        trajectory: with walking patterns, the whole-body joint vectors every
            ``walking.dt``; empty without (the posture carries over the walk).
        walking: the step's footsteps, ZMP and CoM, or None without walking patterns.
    """

    action: ClassVar[str] = "walk"
    pddl: str
    path: BasePath
    trajectory: Trajectory = ()
    walking: StepWalking | None = None

    def __post_init__(self) -> None:
        _set(self, "pddl", str(self.pddl))
        _set(self, "path", as_path(self.path))
        _set(self, "trajectory", as_trajectory(self.trajectory, "walk.trajectory"))
        _check_walking(self)

    @property
    def base_path(self) -> BasePath:
        return self.path


@dataclass(frozen=True, slots=True)
class GraspStep:
    """Standing at ``stance``, the robot takes ``object`` in its hands.

    Attributes:
        pddl: the ground action.
        object: name of the movable object.
        stance: the base pose (x, y, theta) the grasp is made from.
        trajectory: whole-body joint vectors from the walking posture to the grasp.
    """

    action: ClassVar[str] = "grasp"
    pddl: str
    object: str
    stance: Waypoint
    trajectory: Trajectory

    def __post_init__(self) -> None:
        _check_name(self.object, "grasp.object")
        _set(self, "pddl", str(self.pddl))
        _set(self, "stance", as_waypoint(self.stance, "grasp.stance"))
        _set(self, "trajectory", as_trajectory(self.trajectory, "grasp.trajectory"))

    @property
    def base_path(self) -> BasePath:
        return (self.stance,)


@dataclass(frozen=True, slots=True)
class DisplaceStep:
    """The robot moves ``object`` from ``from_pose`` to ``to_pose`` (pushing or carrying).

    Attributes:
        pddl: the ground action.
        object: name of the movable object.
        from_pose: the object's pose (x, y, yaw) before; JSON key ``from``.
        to_pose: the object's pose after; JSON key ``to``.
        path: the robot's base waypoints while it moves the object.
        object_path: the object's waypoints, from ``from_pose`` to ``to_pose``.
        trajectory: whole-body joint vectors along the motion: the holding posture (one
            vector, held along the path) without walking patterns; with them, the walking
            motion every ``walking.dt``, the arms in the holding posture.
        walking: the step's footsteps, ZMP and CoM, or None without walking patterns.
    """

    action: ClassVar[str] = "displace"
    pddl: str
    object: str
    from_pose: Waypoint
    to_pose: Waypoint
    path: BasePath
    object_path: BasePath
    trajectory: Trajectory
    walking: StepWalking | None = None

    def __post_init__(self) -> None:
        _set_moving(self)
        _set(self, "trajectory", as_trajectory(self.trajectory, "displace.trajectory"))
        _check_walking(self)

    @property
    def base_path(self) -> BasePath:
        return self.path


@dataclass(frozen=True, slots=True)
class ReleaseStep:
    """The robot lets go of ``object`` and returns to its walking posture.

    Attributes:
        pddl: the ground action.
        object: name of the movable object.
        trajectory: whole-body joint vectors from the grasp back to walking.
    """

    action: ClassVar[str] = "release"
    pddl: str
    object: str
    trajectory: Trajectory

    def __post_init__(self) -> None:
        _check_name(self.object, "release.object")
        _set(self, "pddl", str(self.pddl))
        _set(self, "trajectory", as_trajectory(self.trajectory, "release.trajectory"))

    @property
    def base_path(self) -> BasePath:
        return ()


@dataclass(frozen=True, slots=True)
class PushStep:
    """With its hands free, the robot walks straight ahead along ``path`` and shoves
    ``object`` in front of it from ``from_pose`` to ``to_pose`` (no grasp, no trajectory).

    Attributes:
        pddl: the ground action.
        object: name of the movable object.
        from_pose: the object's pose (x, y, yaw) before; JSON key ``from``.
        to_pose: the object's pose after; JSON key ``to``.
        path: the robot's base waypoints while it pushes (its heading along the motion).
        object_path: the object's waypoints, one per base waypoint.
    """

    action: ClassVar[str] = "push"
    pddl: str
    object: str
    from_pose: Waypoint
    to_pose: Waypoint
    path: BasePath
    object_path: BasePath

    def __post_init__(self) -> None:
        _set_moving(self)

    @property
    def base_path(self) -> BasePath:
        return self.path


def _check_walking(step: WalkStep | DisplaceStep) -> None:
    """A step with walking fields has one trajectory vector per ``com`` row."""
    walking = step.walking
    if walking is None:
        return
    if not isinstance(walking, StepWalking):
        raise ValueError(f"{step.action}.walking: expected StepWalking, got {type(walking).__name__}")  # noqa: TRY004 (readers catch ValueError)
    if len(step.trajectory) != len(walking.com):
        raise ValueError(f"{step.action}.trajectory: {len(step.trajectory)} joint vectors for "
                         f"{len(walking.com)} walking samples (one every dt)")


WALKING_STEPS = (WalkStep, DisplaceStep)
"""The step kinds that get walking patterns (footsteps, ZMP, CoM) with ``--walking pattern``."""


def _set_moving(step: DisplaceStep | PushStep) -> None:
    """Check and normalise the fields every step that moves an object has (named after the
    step's action in errors: ``displace.from``)."""
    action = step.action
    _check_name(step.object, f"{action}.object")
    _set(step, "pddl", str(step.pddl))
    _set(step, "from_pose", as_waypoint(step.from_pose, f"{action}.from"))
    _set(step, "to_pose", as_waypoint(step.to_pose, f"{action}.to"))
    _set(step, "path", as_path(step.path, f"{action}.path"))
    _set(step, "object_path", as_path(step.object_path, f"{action}.object_path"))


Step = WalkStep | GraspStep | DisplaceStep | ReleaseStep | PushStep

STEP_TYPES: Mapping[str, type] = MappingProxyType(
    {cls.action: cls for cls in (WalkStep, GraspStep, DisplaceStep, ReleaseStep, PushStep)}
)
"""Step classes by their ``action`` name, as written in plan files."""

MOVING_STEPS = (DisplaceStep, PushStep)
"""The step kinds that move an object (each is one displacement: ``object``, ``from_pose``,
``to_pose``, ``path``, ``object_path``)."""


def displaced_objects(steps: Iterable[object]) -> list[str]:
    """The objects the steps move, once per displacement, in order."""
    return [s.object for s in steps if isinstance(s, MOVING_STEPS)]


def _optional_finite(value: float | None, what: str) -> float | None:
    if value is None:
        return None
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{what}: non-finite value {out}")
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class Metrics:
    """What a planning run measured.

    Attributes:
        cost: the value of the plan under the run's cost criterion (None if unsolved).
        walk_distance: total distance walked by the robot base, m (None if unsolved).
        workload: sum of the displaced objects' workloads, kg (None if unsolved).
        planning_time_s: wall-clock seconds spent planning.
        sampler_calls: calls per sampler name (counts >= 0), kept in name order.
        sampler_successes: calls that returned a value, per sampler name, kept in name
            order; each name is one of ``sampler_calls`` and counts at most its calls.
            Empty when not recorded (plans written before it existed).
        walk_bound: the summed lower bounds of the plan's walks, m (the shortest path of
            the robot's inscribed disc between each walk's end poses among the objects
            where they stand then, `envmanip_tamp.plan.walk_bound`); None if not recorded.
        walk_efficiency: ``walk_distance / walk_bound`` (>= 1; 1 when every walk is a
            shortest one); None if not recorded or the bound is 0.
        walk_efficiency_max: the worst single walk's walked length over its bound, walks
            whose bound is under `envmanip_tamp.plan.walk_bound.MIN_BOUND_M` left out;
            None if not recorded or no walk counts.
        footsteps: the plan's footsteps (count); None without walking patterns.
        execution_time_s: how long the robot takes to carry the plan out (s): walking by
            the walking patterns, the whole-body motions at the robot's nominal joint speed;
            None without walking patterns.
    """

    cost: float | None = None
    walk_distance: float | None = None
    workload: float | None = None
    planning_time_s: float = 0.0
    sampler_calls: Mapping[str, int] = field(default_factory=dict)
    sampler_successes: Mapping[str, int] = field(default_factory=dict)
    walk_bound: float | None = None
    walk_efficiency: float | None = None
    walk_efficiency_max: float | None = None
    footsteps: int | None = None
    execution_time_s: float | None = None

    def __post_init__(self) -> None:
        if self.footsteps is not None:
            if isinstance(self.footsteps, bool) or int(self.footsteps) != self.footsteps or self.footsteps < 0:
                raise ValueError(f"metrics.footsteps: expected a count >= 0, got {self.footsteps!r}")
            _set(self, "footsteps", int(self.footsteps))
        execution = _optional_finite(self.execution_time_s, "metrics.execution_time_s")
        if execution is not None and execution < 0:
            raise ValueError(f"metrics.execution_time_s: expected seconds >= 0, got {execution!r}")
        _set(self, "execution_time_s", execution)
        for name in ("cost", "walk_distance", "workload"):
            _set(self, name, _optional_finite(getattr(self, name), f"metrics.{name}"))
        bound = _optional_finite(self.walk_bound, "metrics.walk_bound")
        if bound is not None and bound < 0:
            raise ValueError(f"metrics.walk_bound: expected metres >= 0, got {bound!r}")
        _set(self, "walk_bound", bound)
        for name in ("walk_efficiency", "walk_efficiency_max"):
            ratio = _optional_finite(getattr(self, name), f"metrics.{name}")
            if ratio is not None and ratio <= 0:
                raise ValueError(f"metrics.{name}: expected a ratio > 0, got {ratio!r}")
            _set(self, name, ratio)
        time = _optional_finite(self.planning_time_s, "metrics.planning_time_s")
        if time is None or time < 0:
            raise ValueError(f"metrics.planning_time_s: expected seconds >= 0, got {self.planning_time_s!r}")
        _set(self, "planning_time_s", time)
        calls = {}
        for key in sorted(self.sampler_calls):
            count = self.sampler_calls[key]
            if isinstance(count, bool) or int(count) != count or count < 0:
                raise ValueError(f"metrics.sampler_calls.{key}: expected a count >= 0, got {count!r}")
            calls[str(key)] = int(count)
        _set(self, "sampler_calls", MappingProxyType(calls))
        successes = {}
        for key in sorted(self.sampler_successes):
            count = self.sampler_successes[key]
            if isinstance(count, bool) or int(count) != count or count < 0:
                raise ValueError(f"metrics.sampler_successes.{key}: expected a count >= 0, got {count!r}")
            if int(count) > calls.get(str(key), 0):
                raise ValueError(f"metrics.sampler_successes.{key}: {count} successes but "
                                 f"{calls.get(str(key), 0)} calls")
            successes[str(key)] = int(count)
        _set(self, "sampler_successes", MappingProxyType(successes))

    def __hash__(self) -> int:
        return hash(
            (
                self.cost,
                self.walk_distance,
                self.workload,
                self.planning_time_s,
                tuple(self.sampler_calls.items()),
                tuple(self.sampler_successes.items()),
                self.walk_bound,
                self.walk_efficiency,
                self.walk_efficiency_max,
                self.footsteps,
                self.execution_time_s,
            )
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class Plan:
    """A planning result (`docs/contract.md` section 3).

    Attributes:
        format: always `PLAN_FORMAT`.
        status: a `PlanStatus` (a string of `STATUSES` is taken as one).
        reason: why there is no plan (required unless solved, None when solved).
        scene: the scene's name.
        domain: the domain's name.
        strategy: the strategy that planned (``task-graph``, ``backtrack``, ...).
        cost: the cost criterion (``distance``, ``workload``, ``objects``).
        seed: the random seed of the run.
        displaced: each displaced object once per displacement, in order.
        metrics: what the run measured.
        joint_names: the order of the joint vectors of every trajectory.
        walking: the walking patterns' sole, period and CoM height (`docs/contract.md`
            section 3b), or None for a plan without walking patterns.
        steps: the steps, in execution order (empty unless solved).
    """

    format: str = PLAN_FORMAT
    status: str
    reason: str | None = None
    scene: str
    domain: str
    strategy: str
    cost: str
    seed: int
    displaced: tuple[str, ...] = ()
    metrics: Metrics = field(default_factory=Metrics)
    joint_names: tuple[str, ...] = ()
    walking: WalkingSummary | None = None
    steps: tuple[Step, ...] = ()

    def __post_init__(self) -> None:
        if self.format != PLAN_FORMAT:
            raise ValueError(f"format: expected {PLAN_FORMAT!r}, got {self.format!r}")
        if self.status not in STATUSES:
            raise ValueError(f"status: expected one of {', '.join(STATUSES)}, got {self.status!r}")
        _set(self, "status", PlanStatus(self.status))
        if isinstance(self.seed, bool) or int(self.seed) != self.seed:
            raise ValueError(f"seed: expected an integer, got {self.seed!r}")
        _set(self, "seed", int(self.seed))
        _set(self, "displaced", tuple(str(d) for d in self.displaced))
        _set(self, "joint_names", tuple(str(j) for j in self.joint_names))
        _set(self, "steps", tuple(self.steps))
        for name in ("scene", "domain", "strategy", "cost"):
            _check_name(getattr(self, name), name)
        if self.status == "solved":
            if self.reason is not None:
                raise ValueError("reason: a solved plan has no reason")
        else:
            if not self.reason:
                raise ValueError(f"reason: a {self.status} plan needs a reason")
            if self.steps or self.displaced:
                raise ValueError(f"steps: a {self.status} plan has no steps and displaces nothing")
        for i, step in enumerate(self.steps):
            if not isinstance(step, tuple(STEP_TYPES.values())):
                raise ValueError(f"steps[{i}]: not a step: {type(step).__name__}")  # noqa: TRY004 (readers catch ValueError)
            trajectory = getattr(step, "trajectory", ())
            for q in trajectory:
                if len(q) != len(self.joint_names):
                    raise ValueError(
                        f"steps[{i}].trajectory: joint vectors of length {len(q)}, "
                        f"expected {len(self.joint_names)} (the joint_names)"
                    )
        with_walking = [isinstance(s, WALKING_STEPS) and s.walking is not None for s in self.steps]
        if self.walking is None and any(with_walking):
            raise ValueError("walking: steps have walking fields but the plan has no 'walking'")
        if self.walking is not None and not all(w for s, w in zip(self.steps, with_walking, strict=True)
                                                if isinstance(s, WALKING_STEPS)):
            raise ValueError("walking: every walk and displace step of a plan with 'walking' needs its "
                             "walking fields")
        moved = tuple(displaced_objects(self.steps))
        if self.status == "solved" and moved != self.displaced:
            raise ValueError(
                f"displaced: {list(self.displaced)} differs from the displace and push steps {list(moved)}"
            )

    @property
    def solved(self) -> bool:
        return self.status == "solved"

    def displace_steps(self) -> tuple[DisplaceStep | PushStep, ...]:
        """The displacements (displace and push steps), in order."""
        return tuple(s for s in self.steps if isinstance(s, MOVING_STEPS))

    def base_path(self) -> BasePath:
        """Every base waypoint of the plan in order, consecutive duplicates dropped."""
        out: list[Waypoint] = []
        for step in self.steps:
            for w in step.base_path:
                if not out or out[-1] != w:
                    out.append(w)
        return tuple(out)

    def final_object_poses(self) -> dict[str, Waypoint]:
        """Where each displaced object stands after the plan (x, y, yaw)."""
        return {s.object: s.to_pose for s in self.displace_steps()}

    def final_robot_pose(self) -> Waypoint | None:
        """The robot's last base pose in the plan, or None if it has no base motion."""
        path = self.base_path()
        return path[-1] if path else None
