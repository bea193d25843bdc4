"""The run matrix of a sweep, and what one run produces: a row.

A sweep is every scene x strategy x walk planner x cost x seed (`docs/contract.md` section 6). Each
run is a `RunSpec`, a plain value that can cross process and machine boundaries;
`execute_run` carries one out in the current process (load the inputs, solve, report), which
`envmanip_tamp.bench.executors` does in a fresh process per run. Its result is a `RunRow`,
plus the plan file's text when the planner returned a plan.

Statuses of a row: the plan's (``solved``, ``unsolvable`` proven, ``failed`` given up
without a proof, ``timeout``), ``timeout`` also when the run was killed at its hard time
limit, and ``error`` when it raised or its process died (``reason`` has the message).
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from envmanip_tamp.errors import InputError

log = logging.getLogger(__name__)

RUN_STATUSES = ("solved", "unsolvable", "failed", "timeout", "error")
"""A row's status: the plan's status, or ``error`` (the run raised or its process died)."""

LEGACY_FIELDS = ("shortest_walk_m", "path_efficiency")
"""Fields of rows written by earlier versions, dropped when read back (``--resume``): the
shortest walk with every movable removed and its ratio to the walk taken, replaced by the
plan's walk efficiency."""
DERIVED_FIELDS = ("overrun_s",)
"""Fields `RunRow.to_dict` writes that are computed from the others (not read back)."""

DEFAULT_WALK_PLANNER = "lattice"
"""The planner's default walking planner, `envmanip_tamp.samplers.walking_path.LATTICE`
(spelled out here: importing the samplers takes over a second, too long for every run
process and every row read); also the walk planner of rows from before the walk-planner axis."""

TIME_LIMIT_SLACK = 0.05
TIME_LIMIT_GRACE_S = 0.5
"""A run is within its time limit S when it returns by S + `TIME_LIMIT_SLACK` x S +
`TIME_LIMIT_GRACE_S` (`docs/contract.md` section 1)."""

RunKey = tuple[str, str, str, str, int]
"""``(scene, strategy, walk planner, cost, seed)``: what identifies a run within a sweep."""

Counts = tuple[tuple[str, int], ...]
"""Counts per sampler name, as sorted ``(name, count)`` pairs (picklable, hashable)."""


@dataclass(frozen=True, slots=True)
class SceneRef:
    """A scene of the sweep: its file, its name (from the file) and its movable objects."""

    file: str
    name: str
    movables: int

    @classmethod
    def of(cls, path: Path | str, scene) -> SceneRef:
        """The reference of a loaded `envmanip_tamp.world.scene.Scene` read from ``path``."""
        return cls(str(path), scene.name, len(scene.movable))


@dataclass(frozen=True, slots=True)
class RunSpec:
    """One run of a sweep.

    Attributes:
        domain: path of the PDDL domain file.
        scene_file: path of the scene file.
        scene: the scene's name.
        movables: how many movable objects the scene has.
        strategy: a registered strategy name.
        walk_planner: a name of `envmanip_tamp.samplers.walking_path.walk_planners`.
        cost: a cost criterion name.
        seed: the run's random seed.
        time_limit_s: the planner's wall-clock limit (s).
    """

    domain: str
    scene_file: str
    scene: str
    movables: int
    strategy: str
    walk_planner: str
    cost: str
    seed: int
    time_limit_s: float

    @property
    def key(self) -> RunKey:
        return (self.scene, self.strategy, self.walk_planner, self.cost, self.seed)

    @property
    def label(self) -> str:
        """``scene strategy cost seed N``, for messages (`run_label`)."""
        return run_label(self.key)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunSpec:
        return cls(**{f.name: data[f.name] for f in fields(cls)})


def run_label(key: RunKey) -> str:
    """``scene strategy cost seed N`` (``strategy/walk planner`` for another walk planner
    than the default), for messages."""
    scene, strategy, walk_planner, cost, seed = key
    series = strategy if walk_planner == DEFAULT_WALK_PLANNER else f"{strategy}/{walk_planner}"
    return f"{scene} {series} {cost} seed {seed}"


def load_scenes(domain: Path | str, paths: Sequence[Path | str]) -> dict[SceneRef, Any]:
    """Each scene file loaded against the domain: ``{reference: scene}`` in the given order.

    Raises:
        InputError: the problems of every file together, and a scene name given twice.
    """
    from envmanip_tamp.errors import InputProblem
    from envmanip_tamp.inputs import load_inputs

    scenes: dict[SceneRef, Any] = {}
    files: dict[str, str] = {}
    problems: list[InputProblem] = []
    for path in paths:
        try:
            scene = load_inputs(Path(domain), Path(path)).scene
        except InputError as exc:
            problems.extend(exc.problems)
            continue
        if scene.name in files:
            problems.append(
                InputProblem(
                    str(path), f"scene '{scene.name}' is also {files[scene.name]}", expected="each scene once"
                )
            )
            continue
        files[scene.name] = str(path)
        scenes[SceneRef.of(path, scene)] = scene
    if problems:
        raise InputError(problems)
    return scenes


def run_matrix(
    domain: Path | str,
    scenes: Sequence[SceneRef],
    strategies: Sequence[str],
    costs: Sequence[str],
    seeds: Sequence[int],
    time_limit_s: float,
    walk_planners: Sequence[str] = (DEFAULT_WALK_PLANNER,),
) -> tuple[RunSpec, ...]:
    """Every scene x strategy x walk planner x cost x seed, in that nesting order (scenes
    outermost)."""
    return tuple(
        RunSpec(
            str(domain), s.file, s.name, s.movables, strategy, walk, cost, int(seed), float(time_limit_s)
        )
        for s in scenes
        for strategy in strategies
        for walk in walk_planners
        for cost in costs
        for seed in seeds
    )


def names_from_option(text: str, known: Iterable[str], option: str, what: str) -> tuple[str, ...]:
    """The comma-separated names of ``option`` (duplicates dropped, order kept), each one of
    ``known``.

    Raises:
        InputError: an empty list or an unknown name, naming the known ones.
    """
    known = list(known)
    expected = f"a comma-separated list of {', '.join(known)}"
    names = [n.strip() for n in text.split(",")]
    if not any(names):
        raise InputError.at(option, f"no {what} given", expected=expected)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise InputError.at(option, f"unknown {what} '{unknown[0]}'", expected=expected)
    return tuple(dict.fromkeys(names))


def _counts(values: Mapping[str, int] | Iterable[tuple[str, int]]) -> Counts:
    items = values.items() if isinstance(values, Mapping) else values
    return tuple(sorted((str(k), int(v)) for k, v in items))


@dataclass(frozen=True, slots=True)
class RunRow:
    """The result of one run: a row of ``results.csv`` and ``results.json``.

    Attributes:
        scene, scene_file, movables, strategy, walk_planner, cost, seed, time_limit_s: as
            in `RunSpec` (rows from before the walk-planner axis read back as
            `DEFAULT_WALK_PLANNER`).
        status: one of `RUN_STATUSES`.
        reason: why there is no plan (None when solved).
        planning_time_s: the planner's wall-clock time (s), from when the run began reading
            its inputs (as ``envmanip solve`` counts it); for a killed or crashed run, the
            time until it was seen to end.
        run_time_s: wall-clock time of the whole run (s) as the sweep saw it: from starting
            the run's process to its end.
        wall_s: wall-clock time of the run (s) as its process saw it: from the worker's
            start (`envmanip_tamp.bench.worker`) to its result; None when no run process
            reported (killed, died, or run in the sweep's own process).
        cost_value: the plan's cost under ``cost`` (None unless solved).
        walk_distance_m: total distance walked (m), approaches and carrying included.
        workload: sum of the displaced objects' workloads (kg).
        displaced: each displaced object once per displacement, in order.
        sampler_calls, sampler_successes: per sampler name, calls made and calls that
            returned a value.
        walk_bound_m: the summed lower bounds of the plan's walks (m), see
            `envmanip_tamp.plan.walk_bound`; None unless solved (and recorded).
        walk_efficiency: ``walk_distance_m / walk_bound_m`` (>= 1; 1: every walk is a
            shortest one); None unless solved, or when the bound is 0.
        walk_efficiency_max: the worst single walk's ratio (walks with a bound under 5 cm
            left out); None unless solved, or when no walk counts.
        plan_file: the plan's file, relative to the sweep's folder (None if no plan).
    """

    scene: str
    scene_file: str
    movables: int
    strategy: str
    walk_planner: str
    cost: str
    seed: int
    time_limit_s: float
    status: str
    reason: str | None = None
    planning_time_s: float | None = None
    run_time_s: float | None = None
    wall_s: float | None = None
    cost_value: float | None = None
    walk_distance_m: float | None = None
    workload: float | None = None
    displaced: tuple[str, ...] = ()
    sampler_calls: Counts = ()
    sampler_successes: Counts = ()
    walk_bound_m: float | None = None
    walk_efficiency: float | None = None
    walk_efficiency_max: float | None = None
    plan_file: str | None = None

    def __post_init__(self) -> None:
        if self.status not in RUN_STATUSES:
            raise ValueError(f"status: expected one of {', '.join(RUN_STATUSES)}, got {self.status!r}")
        object.__setattr__(self, "displaced", tuple(str(d) for d in self.displaced))
        object.__setattr__(self, "sampler_calls", _counts(self.sampler_calls))
        object.__setattr__(self, "sampler_successes", _counts(self.sampler_successes))

    @property
    def key(self) -> RunKey:
        return (self.scene, self.strategy, self.walk_planner, self.cost, self.seed)

    @property
    def label(self) -> str:
        return run_label(self.key)

    @property
    def solved(self) -> bool:
        return self.status == "solved"

    @property
    def overrun_s(self) -> float | None:
        """How far the planner's clock went past the time limit: ``max(0, planning_time_s -
        time_limit_s)`` (s); None when the planning time is unknown."""
        if self.planning_time_s is None:
            return None
        return max(0.0, self.planning_time_s - self.time_limit_s)

    @property
    def over_time_limit(self) -> bool:
        """Whether the planner's clock went past S + 5 % + 0.5 s, the contract's bound."""
        tolerated = self.time_limit_s * (1.0 + TIME_LIMIT_SLACK) + TIME_LIMIT_GRACE_S
        return self.planning_time_s is not None and self.planning_time_s > tolerated

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values: lists for ``displaced``, objects for the sampler counts, and
        the derived ``overrun_s``."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["displaced"] = list(self.displaced)
        out["sampler_calls"] = dict(self.sampler_calls)
        out["sampler_successes"] = dict(self.sampler_successes)
        out["overrun_s"] = self.overrun_s
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunRow:
        """The row of `to_dict` (`LEGACY_FIELDS` and `DERIVED_FIELDS` dropped; a row without a
        walk planner is one of `DEFAULT_WALK_PLANNER`); raises KeyError, TypeError or
        ValueError on a bad one."""
        names = {f.name for f in fields(cls)}
        values = {k: v for k, v in data.items() if k not in LEGACY_FIELDS + DERIVED_FIELDS}
        unknown = set(values) - names
        if unknown:
            raise ValueError(f"unknown fields {sorted(unknown)}")
        values.setdefault("walk_planner", DEFAULT_WALK_PLANNER)
        values["sampler_calls"] = _counts(values.get("sampler_calls") or {})
        values["sampler_successes"] = _counts(values.get("sampler_successes") or {})
        return cls(**values)


@dataclass(frozen=True, slots=True)
class RunOutcome:
    """What a run hands back: its row and, when the planner returned one, the plan file's text."""

    row: RunRow
    plan_json: str | None = None

    def to_json(self) -> str:
        return json.dumps({"row": self.row.to_dict(), "plan": self.plan_json})

    @classmethod
    def from_json(cls, text: str) -> RunOutcome:
        """The outcome of `to_json`; raises ValueError, KeyError or TypeError on a bad one."""
        data = json.loads(text)
        return cls(RunRow.from_dict(data["row"]), data.get("plan"))


def spec_row(spec: RunSpec, status: str, reason: str | None, **values: Any) -> RunRow:
    """A row for ``spec`` with the given status and other values (a failed run's row)."""
    return RunRow(
        scene=spec.scene,
        scene_file=spec.scene_file,
        movables=spec.movables,
        strategy=spec.strategy,
        walk_planner=spec.walk_planner,
        cost=spec.cost,
        seed=spec.seed,
        time_limit_s=spec.time_limit_s,
        status=status,
        reason=reason,
        **values,
    )


def plan_row(spec: RunSpec, plan, run_time_s: float) -> RunRow:
    """The row of a plan (an `envmanip_tamp.plan.model.Plan`) returned for ``spec``."""
    m = plan.metrics
    return spec_row(
        spec,
        plan.status,
        plan.reason,
        planning_time_s=m.planning_time_s,
        run_time_s=run_time_s,
        cost_value=m.cost,
        walk_distance_m=m.walk_distance,
        workload=m.workload,
        displaced=plan.displaced,
        sampler_calls=m.sampler_calls,
        sampler_successes=m.sampler_successes,
        walk_bound_m=m.walk_bound,
        walk_efficiency=m.walk_efficiency,
        walk_efficiency_max=m.walk_efficiency_max,
    )


def execute_run(spec: RunSpec) -> RunOutcome:
    """Load the inputs and solve ``spec`` in this process; any exception becomes an ``error`` row.

    OMPL is seeded once per process (`envmanip_tamp.backends.ompl_planning.seed_ompl`), so
    for reproducible plans call this in a fresh process per run, as the executors do.
    """
    from envmanip_tamp.inputs import load_inputs
    from envmanip_tamp.plan.writer import plan_to_json
    from envmanip_tamp.planner import solve

    started = time.perf_counter()  # the planner's clock starts here, as for `envmanip solve`
    try:
        inputs = load_inputs(Path(spec.domain), Path(spec.scene_file))
        plan = solve(
            inputs,
            strategy=spec.strategy,
            cost=spec.cost,
            seed=spec.seed,
            time_limit_s=spec.time_limit_s,
            walk_planner=spec.walk_planner,
            started=started,
        )
    except Exception as exc:  # a crash is a row, never the end of the sweep
        log.debug("run %s raised", spec.label, exc_info=True)
        elapsed = time.perf_counter() - started
        return RunOutcome(
            spec_row(spec, "error", error_message(exc), planning_time_s=elapsed, run_time_s=elapsed)
        )
    return RunOutcome(plan_row(spec, plan, time.perf_counter() - started), plan_to_json(plan))


def error_message(exc: BaseException) -> str:
    """``Type: message`` on one line."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def prepare_reachable_areas(scenes: Iterable, progress=None) -> None:
    """Load, or build and cache, the reachable area of each scenes' robot, once, before the
    runs start (building takes about 30 s; inside a run it would eat its time limit).

    Args:
        scenes: `envmanip_tamp.world.scene.Scene` values.
        progress: ``(done, total)`` callback while building.
    """
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
    from envmanip_tamp.samplers.reachable_area import load_or_build

    seen: set[str] = set()
    for scene in scenes:
        key = str(scene.robot.source)
        if key in seen:
            continue
        seen.add(key)
        load_or_build(PinocchioRobot(scene.robot), progress=progress)


def warm_up(domain: str, scene_files: Sequence[str]) -> int:
    """`prepare_reachable_areas` for scene files (run on each worker of a cluster); returns
    the number of scenes read."""
    from envmanip_tamp.inputs import load_inputs

    scenes = [load_inputs(Path(domain), Path(f)).scene for f in scene_files]
    prepare_reachable_areas(scenes)
    return len(scenes)
