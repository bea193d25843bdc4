"""The planning context of one run: the world's backends, built once, and the run's
random generator and sampler statistics, passed explicitly to the strategies."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.samplers.base import SamplerStats
from envmanip_tamp.samplers.reach_map import ReachableArea
from envmanip_tamp.samplers.reachable_area import load_or_build
from envmanip_tamp.samplers.walking_cache import WalkingCache
from envmanip_tamp.samplers.walking_world import FclWalkingWorld
from envmanip_tamp.symbolic.model import Domain
from envmanip_tamp.world.scene import Scene


@dataclass
class PlanningContext:
    """Everything a strategy works with. Object poses change as displacements are tried;
    `FclCollisionWorld.saved` rolls them back.

    Attributes:
        scene: the validated scene.
        robot: the pinocchio model of the scene's robot.
        collision: the FCL world (footprints on the floor and 3-D robot queries, self
            collision among them).
        walking: the walking-path view of ``collision`` and its cache.
        area: the robot's reachable area.
        rng: the run's random generator; stats: the run's sampler statistics.
        domain: the symbolic domain the run plans with (the generic strategy's actions).
        walk_planner: the walking-path sampler's planner (`envmanip_tamp.samplers.walking_path.
            walk_planners`; default the configuration lattice).
        check_plan: validates a refinement as `envmanip validate` would (the first
            violation, or None); a strategy that gets a violation tries something else
            rather than report a plan the planner would reject.
        walking_mode: ``pattern`` (every walk kept is certified to have footsteps,
            `envmanip_tamp.strategies.walking_patterns`) or ``none`` (base paths only).
    """

    scene: Scene
    robot: PinocchioRobot
    collision: FclCollisionWorld
    walking: FclWalkingWorld
    cache: WalkingCache
    area: ReachableArea
    rng: np.random.Generator
    stats: SamplerStats = field(default_factory=SamplerStats)
    domain: Domain | None = None
    check_plan: Callable[[object], object | None] | None = None
    walk_planner: str = "lattice"
    walking_mode: str = "none"
    walked: dict = field(default_factory=dict, repr=False)
    """Carrying walks whose whole-body walking motion the search found (``pattern``): key
    (object, base path), value the displace step with its walking fields, for the plan's
    walking patterns to reuse (`envmanip_tamp.strategies.walking_patterns.carry_walkable`)."""

    @classmethod
    def build(cls, scene: Scene, *, seed: int, area: ReachableArea | None = None, domain: Domain | None = None,
              progress=None, walk_planner: str = "lattice",
              validator: Callable[[object, PinocchioRobot], object | None] | None = None,
              walking_mode: str = "none") -> PlanningContext:
        """The context of a run on ``scene``. ``validator(refinement, robot)``: the first
        violation of the plan a refinement makes, or None (it becomes `check_plan`)."""
        robot = PinocchioRobot(scene.robot)
        collision = FclCollisionWorld(scene, robot)
        check_plan = None if validator is None else (lambda refinement: validator(refinement, robot))
        return cls(scene, robot, collision, FclWalkingWorld(collision),
                   WalkingCache(), area or load_or_build(robot, progress=progress),
                   np.random.default_rng(seed), domain=domain, check_plan=check_plan, walk_planner=walk_planner,
                   walking_mode=walking_mode)

    def posture_collisions(self, q: np.ndarray, handled: str | None = None) -> list[str]:
        """What a whole-body configuration collides with: scene objects (the handled object
        excepted: the hands touch it), else the robot itself (``link/link``;
        `FclCollisionWorld.posture_collisions`)."""
        return self.collision.posture_collisions(q, ignore=(handled,) if handled else ())
