"""What every sampler shares: budgets, outcomes with failure reasons, statistics.

Running out of budget or failing to find a value is an *outcome*, never an
exception: strategies count failures and try something else.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Generic, TypeVar

from envmanip_tamp.errors import EnvmanipError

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
        time_s: wall-clock seconds (a safety net: searches stop on ``attempts``).
        stop_at: a hard deadline, a ``time.perf_counter()`` value (s), or None: the run's
            time limit. The call ends there whatever ``time_s`` leaves; set it with `until`.

    A strategy with a time limit passes ``BUDGET.until(deadline)`` to every sampler call,
    and a sampler reads its stopping time from `deadline` (or `expired`), never from
    ``time_s`` alone, so that no call outlives the run's limit.
    """

    attempts: int = 50
    time_s: float = 1.0
    stop_at: float | None = None

    def scaled(self, factor: float) -> Budget:
        """A budget ``factor`` times larger (backtracking grows budgets this way); the hard
        deadline stays."""
        return Budget(max(1, round(self.attempts * factor)), self.time_s * factor, self.stop_at)

    def until(self, deadline: float | None) -> Budget:
        """This budget, ending at the ``time.perf_counter()`` value ``deadline`` (s) at the
        latest (the earlier of it and any deadline already set); None changes nothing."""
        if deadline is None:
            return self
        stop = deadline if self.stop_at is None else min(self.stop_at, deadline)
        return Budget(self.attempts, self.time_s, stop)

    def with_attempts(self, attempts: int) -> Budget:
        """The same time and deadline with another number of attempts."""
        return Budget(attempts, self.time_s, self.stop_at)

    def deadline(self) -> float:
        """The ``time.perf_counter()`` value at which a call starting now must stop:
        ``time_s`` from now, or `stop_at` if that comes first."""
        own = time.perf_counter() + self.time_s
        return own if self.stop_at is None else min(own, self.stop_at)

    def expired(self) -> bool:
        """True once the hard deadline `stop_at` has passed."""
        return self.stop_at is not None and time.perf_counter() >= self.stop_at


def past(deadline: float | None) -> bool:
    """True once ``deadline`` (a ``time.perf_counter()`` value; None: never) has passed."""
    return deadline is not None and time.perf_counter() >= deadline


def seconds_left(deadline: float | None) -> float:
    """Seconds (>= 0) until the ``time.perf_counter()`` value ``deadline``; +inf for None."""
    return math.inf if deadline is None else max(0.0, deadline - time.perf_counter())


TIME_LIMIT = "time limit reached"
"""How the detail of every failure caused by the run's deadline begins."""


class TimeLimitReached(EnvmanipError):
    """The run's deadline passed inside a computation that has no partial result (building a
    configuration grid). Strategies turn it into a ``timeout`` status; samplers into a
    ``budget exhausted`` outcome: it never reaches a user as an error.

    ``when``: what was cut short (``"while building the grid"``); the message is
    `TIME_LIMIT` followed by it."""

    def __init__(self, when: str) -> None:
        super().__init__(f"{TIME_LIMIT} {when}")
        self.when = when


def stop_if_past(deadline: float | None, what: str) -> None:
    """Raise `TimeLimitReached` (naming ``what`` was cut short) if ``deadline`` (a
    ``time.perf_counter()`` value, or None for none) has passed."""
    if deadline is not None and time.perf_counter() >= deadline:
        raise TimeLimitReached(f"while {what}")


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
    def success(cls, value: T) -> Outcome[T]:
        return cls(value=value)

    @classmethod
    def fail(cls, failure: Failure, detail: str = "") -> Outcome[T]:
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
