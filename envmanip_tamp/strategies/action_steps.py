"""How a ground action of the domain becomes a plan step: one registry entry per action.

A bound action (its arguments are real objects with values: `envmanip_tamp.strategies.streams`)
is turned into a step of the plan model by the builder of its entry; the plan validator
replays the step by its kind (`envmanip_tamp.validation`). The builders read the values
by the *domain type* of each parameter (``conf``, ``pose``, ``path``, ``traj``, a movable
object), so that an action with other parameters in another order needs no new code, and
only their attributes (``.pose``, ``.waypoints``, ``.length_m``, ``.object_path``,
``.motion``).

The shipped entries are `BUILTIN`; a plugin package adds actions that map onto one of the
plan's step kinds by exposing `ActionStep` values under the entry-point group
`ENTRY_POINT_GROUP` (one per action, named like it). `check_domain_actions` rejects, at
``envmanip check``, a domain action that no entry turns into a plan step.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from importlib.metadata import entry_points
from types import MappingProxyType

from envmanip_tamp.errors import InputError, InputProblem
from envmanip_tamp.plan.model import (
    STEP_TYPES,
    DisplaceStep,
    GraspStep,
    PushStep,
    ReleaseStep,
    Step,
    WalkStep,
)
from envmanip_tamp.symbolic import Domain

ENTRY_POINT_GROUP = "envmanip_tamp.actions"
"""The entry-point group under which plugin packages expose `ActionStep` values."""


@dataclass(frozen=True, slots=True)
class BoundAction:
    """A ground action with real values: ``name``, ``args`` (object names), ``values`` (their
    values, a movable object's value being its name) and ``types`` (the declared type of
    each parameter)."""

    name: str
    args: tuple[str, ...]
    values: tuple[object, ...]
    types: tuple[str, ...]

    @property
    def pddl(self) -> str:
        return "(" + " ".join((self.name, *self.args)) + ")"

    def of_type(self, kind: str) -> list[object]:
        """The values of the parameters declared of type ``kind``, in parameter order."""
        return [v for v, t in zip(self.values, self.types) if t == kind]

    def one(self, kind: str, index: int = 0) -> object:
        """The ``index``-th value of type ``kind``; `ValueError` naming the action if absent."""
        found = self.of_type(kind)
        if len(found) <= index:
            raise ValueError(f"{self.pddl}: expected at least {index + 1} parameter(s) of type {kind!r}")
        return found[index]

    @property
    def obj(self) -> str:
        """The movable object the action handles (the first argument whose value is a name)."""
        for arg, value in zip(self.args, self.values):
            if isinstance(value, str):
                return arg
        raise ValueError(f"{self.pddl}: expected a movable object among the parameters")


@dataclass(frozen=True, slots=True)
class StepPiece:
    """What one action adds to the plan: its ``step``, the metres the base walks in it and
    the object it displaces (its workload is counted), if any."""

    step: Step
    walked_m: float = 0.0
    displaced: str | None = None


Builder = Callable[[BoundAction], StepPiece]


@dataclass(frozen=True, slots=True)
class ActionStep:
    """A domain action and how it becomes a plan step.

    Attributes:
        action: the action's name in the domain.
        step: the plan step kind it becomes (a key of `envmanip_tamp.plan.model.STEP_TYPES`,
            replayed by the validator as that kind).
        build: the bound action -> `StepPiece`.
    """

    action: str
    step: str
    build: Builder

    def __post_init__(self) -> None:
        if self.step not in STEP_TYPES:
            raise ValueError(f"action {self.action!r}: step kind {self.step!r}, expected one of "
                             f"{', '.join(sorted(STEP_TYPES))}")


def _joints(traj: object) -> tuple[tuple[float, ...], ...]:
    return tuple(map(tuple, traj.motion.joints()))


def build_walk(a: BoundAction) -> StepPiece:
    """``walk``: the path's waypoints."""
    path = a.one("path")
    return StepPiece(WalkStep(a.pddl, path.waypoints), path.length_m)


def build_grasp(a: BoundAction) -> StepPiece:
    """``grasp``: the stance (the configuration) and the reach trajectory."""
    return StepPiece(GraspStep(a.pddl, a.obj, a.one("conf").pose.as_tuple(), _joints(a.one("traj"))))


def build_displace(a: BoundAction) -> StepPiece:
    """``displace``: from the first pose to the second along the carrying path, the held
    posture as its trajectory."""
    carry = a.one("path")
    step = DisplaceStep(a.pddl, a.obj, a.one("pose", 0).pose.as_tuple(), a.one("pose", 1).pose.as_tuple(),
                        carry.waypoints, tuple(p.as_tuple() for p in carry.object_path), _joints(a.one("traj")))
    return StepPiece(step, carry.length_m, a.obj)


def build_release(a: BoundAction) -> StepPiece:
    """``release``: the release trajectory."""
    return StepPiece(ReleaseStep(a.pddl, a.obj, _joints(a.one("traj"))))


def build_push(a: BoundAction) -> StepPiece:
    """``push``: from the first pose to the second along the pushing path (no trajectory)."""
    path = a.one("path")
    step = PushStep(a.pddl, a.obj, a.one("pose", 0).pose.as_tuple(), a.one("pose", 1).pose.as_tuple(),
                    path.waypoints, tuple(p.as_tuple() for p in path.object_path))
    return StepPiece(step, path.length_m, a.obj)


BUILTIN: Mapping[str, ActionStep] = MappingProxyType({
    entry.action: entry for entry in (
        ActionStep("walk", WalkStep.action, build_walk),
        ActionStep("grasp", GraspStep.action, build_grasp),
        ActionStep("displace", DisplaceStep.action, build_displace),
        ActionStep("release", ReleaseStep.action, build_release),
        ActionStep("push", PushStep.action, build_push),
    )
})
"""The actions of ``domains/envmanip.pddl`` and ``push`` (``examples/push/``)."""


@cache
def registry() -> Mapping[str, ActionStep]:
    """Every action entry: the shipped ones and the plugins' (read once per process).

    Raises:
        InputError: a plugin entry point that does not load, is not an `ActionStep`, is
            named unlike its action or redefines another one.
    """
    found = dict(BUILTIN)
    for point in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda p: p.name):
        where = f"entry point '{point.name} = {point.value}' of group {ENTRY_POINT_GROUP}"
        try:
            entry = point.load()
        except Exception as exc:  # noqa: BLE001 - a broken plugin is bad input, not a crash
            raise InputError(InputProblem(where, f"does not load: {type(exc).__name__}: {exc}",
                                     expected="an installed plugin that imports")) from None
        if not isinstance(entry, ActionStep) or entry.action != point.name or point.name in found:
            raise InputError(InputProblem(where, f"holds {entry!r}",
                                     expected=f"a new ActionStep for action {point.name!r}"))
        found[entry.action] = entry
    return MappingProxyType(found)


def action_step(name: str) -> ActionStep:
    """The entry of action ``name``; an unknown name raises `KeyError` listing the known ones."""
    known = registry()
    try:
        return known[name]
    except KeyError:
        raise KeyError(f"no plan step for action {name!r}; known: {', '.join(sorted(known))}") from None


def bound_action(domain: Domain, name: str, args: Sequence[str], values: Sequence[object]) -> BoundAction:
    """The `BoundAction` of ``(name args)`` with ``values``, typed by the domain's declaration."""
    types = tuple(p.type for p in domain.action(name).parameters)
    return BoundAction(name, tuple(args), tuple(values), types)


def check_domain_actions(domain: Domain) -> None:
    """Every action of the domain has an entry (a plan step it becomes).

    Raises:
        InputError: at each such action's file and line.
    """
    known = registry()
    problems = []
    for action in domain.actions:
        if action.name in known:
            continue
        where = action.source
        file, line = (where.file, where.line) if where is not None else (str(domain.source_files[0]), None)
        problems.append(InputProblem(
            file, f"action '{action.name}' has no plan step", line,
            expected=f"one of the actions with plan steps [{', '.join(sorted(known))}], or a plugin "
                     f"exposing an ActionStep under the entry-point group {ENTRY_POINT_GROUP}"))
    if problems:
        raise InputError(problems)
