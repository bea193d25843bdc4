"""What every sampler shares: budgets, outcomes with failure reasons, statistics.

Running out of budget or failing to find a value is an *outcome*, never an
exception: strategies count failures and try something else.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Generic, TypeVar

T = TypeVar("T")


class Failure(StrEnum):
    """Why a sampler returned no value."""

    UNREACHABLE = "unreachable"          # IK: the hand cannot get to the target
    UNBALANCED = "unbalanced"            # IK: the centre of mass leaves the support polygon
    JOINT_LIMIT = "joint limit"          # IK: a solution needs a joint beyond its limit
    COLLISION = "collision"              # the result collides with the scene or itself
    NO_PATH = "no path"                  # planning found no path (within its budget)
    PROVEN_NO_PATH = "proven no path"    # the complete check proves no path exists
    NO_CANDIDATE = "no candidate"        # every candidate was rejected
    BUDGET = "budget exhausted"          # attempts or time ran out


@dataclass(frozen=True, slots=True)
class Budget:
    """How much a sampler may spend on one call.

    Attributes:
        attempts: maximum number of candidates or solver restarts.
        time_s: wall-clock seconds.
    """

    attempts: int = 50
    time_s: float = 1.0

    def scaled(self, factor: float) -> "Budget":
        """A budget ``factor`` times larger (backtracking grows budgets this way)."""
        return Budget(max(1, int(round(self.attempts * factor))), self.time_s * factor)

    def deadline(self) -> float:
        """The ``time.perf_counter()`` value at which this budget runs out."""
        return time.perf_counter() + self.time_s


@dataclass(frozen=True, slots=True)
class Outcome(Generic[T]):
    """A sampler's answer: ``value`` on success, else ``failure`` with a ``detail``."""

    value: T | None = None
    failure: Failure | None = None
    detail: str = ""

    def __post_init__(self) -> None:
        if (self.value is None) == (self.failure is None):
            raise ValueError("an Outcome has either a value or a failure")

    @property
    def ok(self) -> bool:
        return self.failure is None

    @classmethod
    def success(cls, value: T) -> "Outcome[T]":
        return cls(value=value)

    @classmethod
    def fail(cls, failure: Failure, detail: str = "") -> "Outcome[T]":
        return cls(failure=failure, detail=detail)

    def __str__(self) -> str:
        return "ok" if self.ok else f"{self.failure}: {self.detail}" if self.detail else str(self.failure)


@dataclass(slots=True)
class SamplerCounter:
    """Calls, successes, failures by reason and time (s) of one sampler."""

    calls: int = 0
    successes: int = 0
    time_s: float = 0.0
    failures: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        return {
            "calls": self.calls,
            "successes": self.successes,
            "time_s": round(self.time_s, 6),
            "failures": dict(sorted(self.failures.items())),
        }


@dataclass(slots=True)
class SamplerStats:
    """Counters per sampler name, owned by one planning run and passed explicitly."""

    counters: dict[str, SamplerCounter] = field(default_factory=dict)

    def record(self, name: str, outcome: Outcome, seconds: float) -> None:
        c = self.counters.setdefault(name, SamplerCounter())
        c.calls += 1
        c.time_s += seconds
        if outcome.ok:
            c.successes += 1
        else:
            key = str(outcome.failure)
            c.failures[key] = c.failures.get(key, 0) + 1

    def call(self, name: str, fn: Callable[..., Outcome[T]], *args, **kwargs) -> Outcome[T]:
        """Call a sampler, recording its outcome and time under ``name``."""
        start = time.perf_counter()
        outcome = fn(*args, **kwargs)
        self.record(name, outcome, time.perf_counter() - start)
        return outcome

    def calls(self) -> dict[str, int]:
        """Calls per sampler name (the plan's ``metrics.sampler_calls``)."""
        return {name: c.calls for name, c in sorted(self.counters.items())}

    def as_dict(self) -> dict[str, dict[str, object]]:
        return {name: c.as_dict() for name, c in sorted(self.counters.items())}
