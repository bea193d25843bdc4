"""Binding a skeleton of the `backtrack` strategy: its optimistic values replaced by real
ones, each sampler called in the state its action is taken in; checks of the bound plan."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from envmanip_tamp.plan.model import Step, WalkStep
from envmanip_tamp.samplers.base import TIME_LIMIT, past
from envmanip_tamp.strategies.action_steps import action_step, bound_action
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.domain_terms import GOAL_PREDICATE, OBJECT_AT, moves_object
from envmanip_tamp.strategies.knowledge import GOAL, Instance, Knowledge
from envmanip_tamp.strategies.optimism import Layer
from envmanip_tamp.strategies.refine import Refinement
from envmanip_tamp.strategies.streams import (
    ConfValue,
    PathValue,
    TrajValue,
    motion_valid,
)
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.problem import Problem
from envmanip_tamp.symbolic.state import State
from envmanip_tamp.symbolic.successors import GroundAction, Task


class BindingFailed(Exception):
    """Binding a skeleton stopped (a sampler failed or an action became inapplicable)."""


@dataclass
class _Binder:
    """Binds one skeleton: optimistic names -> real names, in plan order."""

    k: Knowledge
    layer: Layer
    plan: Sequence[GroundAction]
    level: int
    deadline: float
    mapping: dict[str, str] = field(default_factory=dict)
    index: int = 0
    context: dict = field(default_factory=dict)

    def resolve(self, name: str) -> str:
        if not name.startswith("#"):
            return name
        if name in self.mapping:
            return self.mapping[name]
        if past(self.deadline):
            raise BindingFailed(TIME_LIMIT)
        inst, _ = self.layer.producer[name]
        real = Instance(inst.sampler, tuple(self.resolve(n) for n in inst.inputs))
        if not self.k.offered(real.key, self.level):
            raise BindingFailed(f"{real} has no call left at level {self.level}")
        extra: dict = {}
        covered: list[tuple] = []
        entry = self.k.entry(inst.sampler.name)
        if entry.plan_context:
            extra["keep_free"] = self.later_sweeps()
            extra["moved"] = self.moved_from_now()
            extra["walked_from"] = self.walked_from()
        if entry.inputs.grasp_grouped:
            covered = self.k.alternatives(real, self.level)
            extra["alternatives"] = [self.k.values[key[1][2]] for key in covered]
        outputs = self.k.evaluate(real, self.context, self.level, **extra)
        for key in covered:
            self.k.calls[key] = self.k.calls.get(key, 0) + 1
        if outputs is None:
            raise BindingFailed(f"{real} failed")
        if covered and not any(f[0] == entry.certifies and f[1:4] == real.inputs and f[4] == outputs[0]
                               for f in self.k.facts):
            raise BindingFailed(f"{real}: the stance found is for another grasp")
        for optimistic, actual in zip(self.layer.made[inst.key], outputs):
            self.mapping[optimistic] = actual
        return self.mapping[name]

    def walked_from(self):
        """Where the robot stood before its last walk (the walk to the goal the
        displacement keeps free starts there, paper VII-A), or None."""
        for action in reversed(self.plan[:self.index]):
            if action_step(action.name).step == WalkStep.action:
                value = self.k.values.get(self.mapping.get(action.args[0], action.args[0]))
                return value.pose if isinstance(value, ConfValue) else None
        return None

    def moved_from_now(self) -> tuple[str, ...]:
        """The objects the skeleton displaces from the current action on."""
        domain = self.k.domain
        return tuple(sorted({a.args[0] for a in self.plan[self.index:] if moves_object(domain.action(a.name))}))

    def later_sweeps(self) -> list:
        """The corridors of the real paths later actions of the skeleton take."""
        out = []
        for action in self.plan[self.index + 1:]:
            for arg in action.args:
                value = self.k.values.get(self.mapping.get(arg, arg))
                if isinstance(value, PathValue):
                    out.append(value.sweep)
                    if value.object_sweep is not None:
                        out.append(value.object_sweep)
        return out


def bind_skeleton(k: Knowledge, layer: Layer, plan: Sequence[GroundAction], level: int,
                  deadline: float) -> tuple[list[tuple[str, tuple[str, ...]]], list[dict]]:
    """The skeleton with every optimistic object replaced by a sampler's real output, each
    sampler called in the state its action is taken in; `BindingFailed` if one fails or
    an action is not applicable with the values found."""
    binder = _Binder(k, layer, plan, level, deadline)
    checker = _Checker(k)
    bound: list[tuple[str, tuple[str, ...]]] = []
    contexts: list[dict] = []
    for index, action in enumerate(plan):
        binder.index = index
        binder.context = checker.context()
        contexts.append(binder.context)
        args = tuple(binder.resolve(a) for a in action.args)
        checker.step(action.name, args)
        bound.append((action.name, args))
    if not checker.goal_reached():
        raise BindingFailed("the bound plan does not reach the goal")
    return bound, contexts


class _Checker:
    """Replays bound actions on the real facts with the symbolic engine."""

    def __init__(self, k: Knowledge):
        self.k = k
        self.atoms = frozenset(k.init)
        self._task: Task | None = None
        self._size = -1

    def task(self) -> Task:
        size = len(self.k.facts) + len(self.k.values)
        if self._task is None or size != self._size:
            problem = Problem(self.k.domain, dict(self.k.types), frozenset(self.k.init | self.k.facts),
                              dict(self.k.numeric), m.Atom(GOAL_PREDICATE, (GOAL,)), source="<backtrack>")
            self._task, self._size = Task(problem), size
        return self._task

    def context(self) -> dict:
        """Where each object stands in the current state."""
        return {a[1]: self.k.values[a[2]].pose for a in self.atoms if a[0] == OBJECT_AT}

    def step(self, name: str, args: tuple[str, ...]) -> None:
        """Apply ``(name args)`` if it is applicable in the current state, else raise."""
        task = self.task()
        state = State(self.atoms, task.initial_state.metrics)
        for action in task.applicable(state):
            if action.name == name and action.args == args:
                self.atoms = task.apply(state, action).atoms
                return
        raise BindingFailed(f"({name} {' '.join(args)}) is not applicable with the values found")

    def goal_reached(self) -> bool:
        return (GOAL_PREDICATE, GOAL) in self.atoms


def check_motions(k: Knowledge, bound: Sequence[tuple[str, tuple[str, ...]]],
                  contexts: Sequence[dict]) -> None:
    """Check the whole-body motions of a bound plan against the objects where they stand
    at each step (``contexts``; a motion found in one state may be used in another); a
    motion that fails loses its facts and the plan is rejected."""
    for (name, args), context in zip(bound, contexts):
        for arg in args:
            value = k.values[arg]
            if isinstance(value, TrajValue) and not motion_valid(k.world, value, context):
                k.forget({arg})
                raise BindingFailed(f"the motion {arg} of ({name} ...) collides where the objects stand then")


def check_plan(ctx: PlanningContext, k: Knowledge, bound: Sequence[tuple[str, tuple[str, ...]]],
               refinement: Refinement) -> None:
    """Validate the plan as `envmanip validate` would (``ctx.check_plan``); on a violation the
    values of the step at fault lose their facts and the plan is rejected."""
    if ctx.check_plan is None:
        return
    violation = ctx.check_plan(refinement)
    if violation is None:
        return
    step = getattr(violation, "step", None)
    if step is not None and 0 <= step < len(bound):
        k.forget({a for a in bound[step][1] if isinstance(k.values.get(a), (PathValue, TrajValue))})
    raise BindingFailed(f"the plan fails validation: {violation}")


def refinement_of(k: Knowledge, bound: Sequence[tuple[str, tuple[str, ...]]]) -> Refinement:
    """The plan steps of a bound plan and its measures: each action becomes a step by its
    entry in `envmanip_tamp.strategies.action_steps` (`KeyError` for an action without one:
    ``envmanip check`` rejects such a domain)."""
    steps: list[Step] = []
    displaced: list[str] = []
    walked = workload = 0.0
    for name, args in bound:
        piece = action_step(name).build(bound_action(k.domain, name, args, [k.values.get(a) for a in args]))
        steps.append(piece.step)
        walked += piece.walked_m
        if piece.displaced is not None:
            workload += k.world.ctx.scene.movable_named(piece.displaced).workload
            displaced.append(piece.displaced)
    return Refinement(tuple(steps), tuple(displaced), walked, workload)
