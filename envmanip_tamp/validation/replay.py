"""The replay of a plan: the state it carries from step to step (object poses, the robot's
pose, what it holds), the checks of each step kind in order, and `validate_plan`."""

from __future__ import annotations

import math
from dataclasses import replace

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.plan.model import (
    DisplaceStep,
    GraspStep,
    Plan,
    PushStep,
    ReleaseStep,
    Step,
    WalkStep,
    displaced_objects,
)
from envmanip_tamp.validation import continuity, paths
from envmanip_tamp.validation.balance import BodyChecks
from envmanip_tamp.validation.base import Violation, as_pose, fmt, near
from envmanip_tamp.validation.carried import Carry, carried_path, grasped
from envmanip_tamp.world.scene import Scene
from envmanip_tamp.world.se2 import wrap_angle


class _Replay:
    """The state of a replay: object poses, the robot's pose, what it holds."""

    def __init__(self, plan: Plan, scene: Scene, robot: PinocchioRobot | None, deadline: float | None = None):
        self.plan, self.scene = plan, scene
        self.robot = robot if robot is not None else PinocchioRobot(scene.robot)
        self.fcl = FclCollisionWorld(scene, self.robot)
        self.body = BodyChecks(scene, self.robot, self.fcl, deadline=deadline)
        self.poses = {obj.name: obj.pose.as_tuple() for obj in scene.movable}
        self.here: tuple[float, float, float] | None = None
        self.held: str | None = None
        self.carry: Carry | None = None
        self.posture: tuple[int, tuple[float, ...]] | None = None  # step index, last joint vector

    # --- the plan ------------------------------------------------------------------------

    def run(self) -> Violation | None:
        plan = self.plan
        if plan.status != "solved":
            return Violation(None, "status", f"status {plan.status!r}, not 'solved'")
        if not plan.steps:
            return Violation(None, "status", "a solved plan without steps")
        if tuple(plan.joint_names) != tuple(self.robot.joint_names):
            return Violation(None, "joint_names", f"{len(plan.joint_names)} joint names differ from "
                             f"the robot's {len(self.robot.joint_names)} "
                             f"({', '.join(self.robot.joint_names[:3])}, ...)")
        for i, step in enumerate(plan.steps):
            found = self._step(i, step)
            if found is not None:
                return found
        last = len(plan.steps) - 1
        if self.held is not None:
            return Violation(last, "holding", f"the plan ends holding {self.held}")
        found = self._goal(last)
        if found is not None:
            return found
        moved = displaced_objects(plan.steps)
        if list(plan.displaced) != moved:
            return Violation(None, "displaced", f"{list(plan.displaced)} differs from the objects "
                             f"of the displace and push steps {moved}")
        return None

    def _step(self, i: int, step: Step) -> Violation | None:
        self.body.in_time()
        path = step.base_path
        if path:
            if self.here is None:
                if not near(path[0], self.scene.start.as_tuple()):
                    return Violation(i, "start", f"begins at {fmt(path[0])}, not at the start "
                                     f"{fmt(self.scene.start.as_tuple())}")
            elif not near(path[0], self.here):
                return Violation(i, "continuity", f"begins at {fmt(path[0])}, not where the "
                                 f"robot stands {fmt(self.here)}")
        elif self.here is None:
            return Violation(i, "start", f"the plan begins with a {step.action} step, without a "
                             "base pose")
        return getattr(self, _REPLAYS[step.action])(i, step)

    def _walk(self, i: int, step: WalkStep) -> Violation | None:
        if self.held is not None:
            return Violation(i, "holding", f"walks holding {self.held}")
        found = paths.base_path(self.fcl, self.scene, i, step.path, ())
        self.here = step.path[-1]
        if found is None and (step.trajectory or step.walking is not None):
            found = self._walking(i, step)
        return found

    def _walking(self, i: int, step: WalkStep | DisplaceStep) -> Violation | None:
        """A walk or displace step's walking fields and trajectory (`walking.check_walking`),
        continuous with the steps around it [``joint_jump_between_steps``, ``joint_continuity``]."""
        if step.walking is None:
            return Violation(i, "walking_fields", f"a {step.action} step with a trajectory but no "
                             "walking fields (footsteps, zmp, com, dt)")
        from envmanip_tamp.validation.walking import check_walking  # the walking library: only for such steps

        found = self._between(i, step)
        if found is None:
            found = check_walking(self.body, self.plan, i, step, self.poses)
        if found is None:
            found = continuity.inside_step(i, step.trajectory, self.robot.joint_names)
        self.posture = (i, step.trajectory[-1])
        return found

    def _grasp(self, i: int, step: GraspStep) -> Violation | None:
        if self.held is not None:
            return Violation(i, "holding", f"grasps {step.object} holding {self.held}")
        if step.object not in self.poses:
            return Violation(i, "holding", f"no movable object {step.object!r} in the scene")
        self.here = step.stance
        found = self._between(i, step)
        if found is None:
            found = paths.base_path(self.fcl, self.scene, i, step.base_path, ())
        if found is None:
            found = self._trajectory(i, step, step.stance, step.object)
        if found is None:
            found = self.body.grasp_point(i, step, self.poses[step.object])
        if found is None:
            self.carry = grasped(self.body, step, self.poses[step.object])
        self.held = step.object
        return found

    def _between(self, i: int, step: GraspStep | DisplaceStep | ReleaseStep) -> Violation | None:
        """[``joint_jump_between_steps``] the step begins in the last posture before it."""
        if not step.trajectory:
            return None
        return continuity.between_steps(i, step.trajectory[0], self.posture, self.robot.joint_names)

    def _trajectory(self, i: int, step: GraspStep | DisplaceStep | ReleaseStep,
                    stance: tuple[float, float, float], handled: str) -> Violation | None:
        """The whole-body checks of the step's trajectory, then [``joint_continuity``]; the
        step's last posture is the one the next trajectory must begin with."""
        found = self.body.trajectory(i, step, stance, handled)
        if found is None:
            found = continuity.inside_step(i, step.trajectory, self.robot.joint_names)
        if step.trajectory:
            self.posture = (i, step.trajectory[-1])
        return found

    def _moved_from(self, i: int, step: DisplaceStep | PushStep) -> Violation | None:
        """[``from_pose``, ``object_path``] the object moves from where it stands, along its path."""
        name = step.object
        current = self.poses[name]
        if not near(step.from_pose, current):
            return Violation(i, "from_pose", f"'from' {fmt(step.from_pose)} is not where {name} "
                             f"stands, {fmt(current)}")
        if not near(step.object_path[0], step.from_pose) or not near(step.object_path[-1], step.to_pose):
            return Violation(i, "object_path", f"object_path runs {fmt(step.object_path[0])} -> "
                             f"{fmt(step.object_path[-1])}, not 'from' {fmt(step.from_pose)} -> "
                             f"'to' {fmt(step.to_pose)}")
        return None

    def _displace(self, i: int, step: DisplaceStep) -> Violation | None:
        name = step.object
        if self.held != name:
            what = f"holding {self.held}" if self.held else "with the hands free"
            return Violation(i, "holding", f"displaces {name} {what}")
        found = self._moved_from(i, step)
        if found is not None:
            return found
        last = (lambda: self._walking(i, step)) if step.walking is not None else (
            lambda: self._trajectory(i, step, step.path[0], name))
        held = (lambda: None) if step.walking is not None else (lambda: self.body.held_along(i, step))
        checks = (lambda: self._between(i, step),
                  lambda: paths.base_path(self.fcl, self.scene, i, step.path, (name,)),
                  lambda: self._carried(i, step), held,
                  lambda: paths.object_path(self.fcl, self.scene, i, step),
                  lambda: paths.rigid(i, step), lambda: paths.within_range(self.scene, i, step),
                  last)
        found = next((v for v in (check() for check in checks) if v is not None), None)
        self._moved(step)
        return found

    def _carried(self, i: int, step: DisplaceStep) -> Violation | None:
        """[``carried_object_collision``] the object in the hands, in 3-D, along the step."""
        if self.carry is None or self.carry.object != step.object:
            return None
        if step.walking is not None:  # the held posture: the arms keep it while the legs walk
            step = replace(step, trajectory=step.trajectory[-1:], walking=None)
        return carried_path(self.body, i, step, self.carry)

    def _push(self, i: int, step: PushStep) -> Violation | None:
        name = step.object
        if self.held is not None:
            return Violation(i, "holding", f"pushes {name} holding {self.held}")
        if name not in self.poses:
            return Violation(i, "holding", f"no movable object {name!r} in the scene")
        found = self._moved_from(i, step)
        if found is not None:
            return found
        checks = (lambda: paths.push_contact(self.fcl, self.scene, i, step),
                  lambda: paths.push_direction(i, step),
                  lambda: paths.base_path(self.fcl, self.scene, i, step.path, (name,)),
                  lambda: paths.object_path(self.fcl, self.scene, i, step),
                  lambda: paths.rigid(i, step), lambda: paths.within_range(self.scene, i, step))
        found = next((v for v in (check() for check in checks) if v is not None), None)
        self._moved(step)
        return found

    def _moved(self, step: DisplaceStep | PushStep) -> None:
        """The robot ends where the step's path ends, the object at its ``to`` pose."""
        self.here = step.path[-1]
        self.poses[step.object] = step.to_pose
        self.fcl.set_object_pose(step.object, as_pose(step.to_pose))

    def _release(self, i: int, step: ReleaseStep) -> Violation | None:
        if self.held != step.object:
            what = f"holding {self.held}" if self.held else "with the hands free"
            return Violation(i, "holding", f"releases {step.object} {what}")
        self.held, self.carry = None, None
        found = self._between(i, step)
        return found if found is not None else self._trajectory(i, step, self.here, step.object)

    def _goal(self, last: int) -> Violation | None:
        goal = self.scene.goal
        end = self.here
        off = math.hypot(end[0] - goal.x, end[1] - goal.y)
        if off > goal.position_tolerance + 1e-9:
            return Violation(last, "goal", f"ends at {fmt(end)}, {off:.3f} m from the goal "
                             f"({goal.position_tolerance:.3f} m allowed)")
        if goal.yaw is not None:
            turn = abs(wrap_angle(end[2] - goal.yaw))
            if turn > goal.heading_tolerance + 1e-9:
                return Violation(last, "goal", f"ends heading {end[2]:.3f} rad, {turn:.3f} rad from "
                                 f"the goal's ({goal.heading_tolerance:.3f} rad allowed)")
        return None


_REPLAYS = {WalkStep.action: "_walk", GraspStep.action: "_grasp", DisplaceStep.action: "_displace",
            ReleaseStep.action: "_release", PushStep.action: "_push"}
"""How the replay checks each step kind (`envmanip_tamp.plan.model.STEP_TYPES`): its method."""


def validate_plan(plan: Plan, scene: Scene, *, robot: PinocchioRobot | None = None,
                  deadline: float | None = None) -> Violation | None:
    """The first violation of the plan's invariants in plan order, or None if it is valid.

    plan: the plan to check; scene: the scene it was planned in (objects start where it
    puts them); robot: the scene's robot model (built from ``scene.robot`` if None);
    deadline: a ``time.perf_counter()`` value (s) by which to finish, checked before every
    step and every posture, else `ValidationTimeout` is raised (a plan of long walking
    motions takes seconds); None: no deadline. See `envmanip_tamp.validation` for the checks
    and their order.
    """
    return _Replay(plan, scene, robot, deadline).run()
