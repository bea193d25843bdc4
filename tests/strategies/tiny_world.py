"""A tiny pure-Python planning world for the unit tests of the backtrack layers (in the
spirit of pyperplan's dummy task): a robot hops between named configurations on a line;
the ``hop`` sampler makes the path between two of them, failing where told to."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

from envmanip_tamp.samplers.base import Failure, Outcome
from envmanip_tamp.samplers.registry import RetryPolicy, SamplerEntry
from envmanip_tamp.strategies.knowledge import GOAL, START, Knowledge, derive_roles
from envmanip_tamp.strategies.streams import ConfValue
from envmanip_tamp.symbolic import parse_domain
from envmanip_tamp.world.shapes import Pose2D

TINY_DOMAIN = """\
(define (domain tiny)
  (:requirements :strips :typing :action-costs :numeric-fluents)
  (:types movable conf path)
  (:predicates (robot-at ?q - conf) (hop-path ?q1 ?q2 - conf ?t - path))
  (:functions (walk-distance) - number (path-length ?t - path) - number)
  (:action walk
    :parameters (?q1 ?q2 - conf ?t - path)
    :precondition (and (robot-at ?q1) (hop-path ?q1 ?q2 ?t))
    :effect (and (not (robot-at ?q1)) (robot-at ?q2) (increase (walk-distance) (path-length ?t))))
  (:sampler hop
    :inputs (?q1 ?q2 - conf)
    :outputs (?t - path)
    :certified (hop-path ?q1 ?q2 ?t)))
"""


@dataclass(frozen=True, slots=True)
class HopPath:
    """A straight path: its waypoints and length (m)."""

    waypoints: tuple[tuple[float, float, float], ...]
    length_m: float


@dataclass
class TinyWorld:
    """What the ``hop`` stream sees: the attempts (by call) that fail, and every call made."""

    failing: set[int] = field(default_factory=set)
    calls: list[tuple[Pose2D, Pose2D, int]] = field(default_factory=list)


def hop(world: TinyWorld, inputs: Sequence[object], context, *, attempt: int) -> Outcome[tuple]:
    """``hop (q1 q2) -> (t)``: the straight path, or a failure on a failing attempt."""
    q1, q2 = inputs
    world.calls.append((q1.pose, q2.pose, attempt))
    if attempt in world.failing:
        return Outcome.fail(Failure.NO_PATH, f"attempt {attempt} told to fail")
    return Outcome.success((HopPath((q1.pose.as_tuple(), q2.pose.as_tuple()), q1.pose.distance_to(q2.pose)),))


HOP = SamplerEntry("hop", "sampler", "hop-path", "tests.strategies.tiny_world:hop", path_estimate="walk",
                   retry=RetryPolicy(calls_per_level=2))
SAMPLERS = MappingProxyType({HOP.name: HOP})


def tiny_knowledge(tmp_path, *, failing: Sequence[int] = (), goal_x: float = 3.0) -> Knowledge:
    """Knowledge of the tiny world: the robot at x = 0, the goal at ``goal_x`` (m)."""
    path = tmp_path / "tiny.pddl"
    path.write_text(TINY_DOMAIN)
    domain = parse_domain(path)
    k = Knowledge(domain, TinyWorld(set(failing)), derive_roles(domain), samplers=SAMPLERS)
    k.values[START], k.types[START] = ConfValue(Pose2D(0.0, 0.0, 0.0)), "conf"
    k.values[GOAL], k.types[GOAL] = ConfValue(Pose2D(goal_x, 0.0, 0.0), goal=True), "conf"
    k.sources.add(START)
    k.targets.add(GOAL)
    k.init.add(("robot-at", START))
    return k
