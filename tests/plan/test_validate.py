"""Plan validation: a plan built by the real samplers validates, and each mutation of it that
breaks one invariant of contract section 3 is rejected at the right step by the right check."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.plan.model import DisplaceStep, GraspStep, Metrics, Plan, ReleaseStep, WalkStep
from envmanip_tamp.plan.reader import plan_from_json
from envmanip_tamp.plan.writer import plan_to_json
from envmanip_tamp.samplers.base import Budget
from envmanip_tamp.samplers.motion_phases import reach_motion, release_motion
from envmanip_tamp.samplers.walking_path import sample_walking_path
from envmanip_tamp.samplers.walking_world import FclWalkingWorld
from envmanip_tamp.samplers.whole_body_ik import grasp_targets, solve_grasp_posture
from envmanip_tamp.validation import CHECKS, Violation, validate_plan
from envmanip_tamp.world.scene import Goal
from envmanip_tamp.world.shapes import Box, FixedObject, Pose2D
from tests.plan.conftest import fixture_scene

CHAIR = "chair_1"
STANCE = Pose2D(2.35, 2.0, 0.0)          # behind the chair's backrest, facing the doorway
PULL = (-0.7, -0.9)                       # the chair is pulled back and aside by this (m)
# Plan steps: 0 walk, 1 grasp, 2 displace, 3 release, 4 walk.
WALK, GRASP, DISPLACE, RELEASE, LAST = range(5)


def _walk(world, start: Pose2D, goal: Goal, pddl: str) -> WalkStep:
    outcome = sample_walking_path(FclWalkingWorld(world), start, goal, rng=np.random.default_rng(0))
    assert outcome.ok, str(outcome)
    return WalkStep(pddl, outcome.value.as_array())


def _grasp_posture(robot, world, stance, targets):
    outcome = solve_grasp_posture(robot, stance, targets, rng=np.random.default_rng(0),
                                  budget=Budget(10, 5.0),
                                  collides=lambda q: world.robot_collisions(q, ignore=(CHAIR,)))
    assert outcome.ok, str(outcome)
    return outcome.value


@pytest.fixture(scope="session")
def scene():
    return fixture_scene("validate_doorway")


@pytest.fixture(scope="session")
def robot(scene) -> PinocchioRobot:
    return PinocchioRobot(scene.robot)


@pytest.fixture(scope="session")
def plan(scene, robot) -> Plan:
    """Walk behind the chair, grasp its backrest, pull it out of the doorway, let go, walk
    through to the goal: every geometric payload from the samplers."""
    world = FclCollisionWorld(scene, robot)
    chair = scene.movable_named(CHAIR)
    valid = lambda q: not world.robot_collisions(q, ignore=(CHAIR,))
    walk_in = _walk(world, scene.start, Goal(STANCE.x, STANCE.y, STANCE.yaw, 1e-3, 1e-3), "(walk q0 q1)")

    targets = grasp_targets(chair.type.grasps[0], chair.pose)
    grasp = _grasp_posture(robot, world, STANCE, targets)
    reach = reach_motion(robot, STANCE, grasp, targets, valid=valid, rng=np.random.default_rng(0),
                         budget=Budget(3, 10.0))
    assert reach.ok, str(reach)

    to_pose = Pose2D(chair.pose.x + PULL[0], chair.pose.y + PULL[1], chair.pose.yaw)
    end = Pose2D(STANCE.x + PULL[0], STANCE.y + PULL[1], STANCE.yaw)
    displace = DisplaceStep("(displace chair_1 p0 p1 q1 q2)", CHAIR, chair.pose.as_tuple(),
                            to_pose.as_tuple(), [STANCE.as_tuple(), end.as_tuple()],
                            [chair.pose.as_tuple(), to_pose.as_tuple()], [reach.value.joints()[-1]])

    world.set_object_pose(CHAIR, to_pose)
    targets_after = grasp_targets(chair.type.grasps[0], to_pose)
    regrasp = _grasp_posture(robot, world, end, targets_after)
    release = release_motion(robot, end, regrasp, targets_after, valid=valid,
                             rng=np.random.default_rng(0), budget=Budget(3, 10.0))
    assert release.ok, str(release)
    walk_out = _walk(world, end, scene.goal, "(walk q2 q3)")

    return Plan(status="solved", scene=scene.name, domain="envmanip", strategy="task-graph",
                cost="distance", seed=0, displaced=(CHAIR,),
                metrics=Metrics(cost=1.0, walk_distance=1.0, workload=3.0, planning_time_s=0.0),
                joint_names=robot.joint_names,
                steps=(walk_in,
                       GraspStep("(grasp chair_1 q1 p0)", CHAIR, STANCE.as_tuple(), reach.value.joints()),
                       displace,
                       ReleaseStep("(release chair_1 q2 p1)", CHAIR, release.value.joints()),
                       walk_out))


def test_the_sampled_plan_is_valid(plan, scene, robot):
    start = time.perf_counter()
    assert validate_plan(plan, scene, robot=robot) is None
    vectors = sum(len(getattr(s, "trajectory", ())) for s in plan.steps)
    print(f"validated {len(plan.steps)} steps, {vectors} joint vectors "
          f"in {time.perf_counter() - start:.2f} s")


def test_the_plan_file_round_trip_is_valid(plan, scene, robot):
    """Rounding to 6 decimals in the file keeps the plan valid (the tolerances allow it)."""
    assert validate_plan(plan_from_json(plan_to_json(plan)), scene, robot=robot) is None


def test_a_robot_model_is_built_when_none_is_given(plan, scene):
    assert validate_plan(plan, scene) is None


# --- mutations: each breaks exactly one invariant ---------------------------------------------

def _step(plan: Plan, index: int, **changes) -> Plan:
    steps = list(plan.steps)
    steps[index] = replace(steps[index], **changes)
    return replace(plan, steps=tuple(steps))


def _shifted(path, dx=0.0, dy=0.0, dyaw=0.0):
    return [(x + dx, y + dy, t + dyaw) for x, y, t in path]


def _joint(robot, name):
    return robot.joint_names.index(name)


def gap(plan, robot):
    walk = plan.steps[LAST]
    return _step(plan, LAST, path=[(walk.path[0][0] + 0.05, *walk.path[0][1:]), *walk.path[1:]])


def wrong_start(plan, robot):
    return _step(plan, WALK, path=_shifted(plan.steps[WALK].path, dy=0.1))


def through_the_wall(plan, robot):
    walk = plan.steps[LAST]
    return _step(plan, LAST, path=[walk.path[0], (2.4, 0.3, 0.0), (3.6, 0.3, 0.0), (5.0, 2.0, 0.0)])


def object_on_the_wall(plan, robot):
    d = plan.steps[DISPLACE]
    to = (d.to_pose[0] + 0.5, d.to_pose[1], d.to_pose[2])   # the chair pulled into wall_south
    end = (d.path[-1][0] + 0.5, *d.path[-1][1:])
    return _step(plan, DISPLACE, to_pose=to, object_path=[d.object_path[0], to], path=[d.path[0], end])


def object_dropped_on_the_corridor(plan, robot):
    # The chair pulled straight back (not aside) lands on the way to the goal.
    d = plan.steps[DISPLACE]
    to = (d.to_pose[0], d.from_pose[1], d.to_pose[2])
    end = (d.path[-1][0], d.path[0][1], d.path[-1][2])
    plan = _step(plan, DISPLACE, to_pose=to, object_path=[d.object_path[0], to], path=[d.path[0], end])
    return _step(plan, LAST, path=[end, (5.0, 2.0, 0.0)])


def object_not_held(plan, robot):
    d = plan.steps[DISPLACE]
    to = (d.to_pose[0] + 0.1, d.to_pose[1] + 0.1, d.to_pose[2])
    return _step(plan, DISPLACE, to_pose=to, object_path=[d.object_path[0], to])


def object_path_not_at_to(plan, robot):
    d = plan.steps[DISPLACE]
    return _step(plan, DISPLACE, object_path=[d.object_path[0], (d.to_pose[0], d.to_pose[1] + 0.3, 0.0)])


def wrong_from(plan, robot):
    d = plan.steps[DISPLACE]
    start = (d.from_pose[0], d.from_pose[1] + 0.1, d.from_pose[2])
    return _step(plan, DISPLACE, from_pose=start, object_path=[start, d.to_pose])


def beyond_a_joint_limit(plan, robot):
    k = _joint(robot, "RARM_JOINT0")
    upper = robot.joint_limits()[1][k]
    rows = [list(q) for q in plan.steps[RELEASE].trajectory]
    rows[-1][k] = upper + 0.01
    return _step(plan, RELEASE, trajectory=rows)


def unbalanced(plan, robot):
    # Both ankles pitched by the same angle: the soles stay on the stance, the body leans
    # over them and the CoM leaves the support polygon.
    rows = [list(q) for q in plan.steps[RELEASE].trajectory]
    for name in ("RLEG_JOINT4", "LLEG_JOINT4"):
        rows[-1][_joint(robot, name)] += 0.3
    return _step(plan, RELEASE, trajectory=rows)


def left_foot_lifted(plan, robot):
    rows = [list(q) for q in plan.steps[RELEASE].trajectory]
    rows[-1][_joint(robot, "LLEG_JOINT3")] = 1.1          # the left knee bent further
    return _step(plan, RELEASE, trajectory=rows)


def arms_crossed(plan, robot):
    rows = [list(q) for q in plan.steps[RELEASE].trajectory]
    for side, sign in (("R", 1.0), ("L", -1.0)):
        for joint, value in ((0, -1.57), (1, 0.17 * sign), (2, 1.5 * sign), (3, -1.5)):
            rows[-1][_joint(robot, f"{side}ARM_JOINT{joint}")] = value
    return _step(plan, RELEASE, trajectory=rows)


def empty_trajectory(plan, robot):
    return _step(plan, RELEASE, trajectory=[])


def hand_off_the_grasp(plan, robot):
    # The grasp stops in the walking posture (a one-vector trajectory: no joint jump inside it).
    return _step(plan, GRASP, trajectory=plan.steps[GRASP].trajectory[:1])


def goal_missed(plan, robot):
    walk = plan.steps[LAST]
    return _step(plan, LAST, path=[*walk.path[:-1], (walk.path[-1][0] - 0.2, *walk.path[-1][1:])])


def displaced_wrong(plan, robot):
    # The plan model refuses to build it (a plan read from a file is checked too), so the
    # validator's own check is reached here by editing a copy past the model's checks.
    with pytest.raises(ValueError, match="displaced"):
        replace(plan, displaced=())
    wrong = replace(plan)
    object.__setattr__(wrong, "displaced", ())
    return wrong


def joint_names_wrong(plan, robot):
    return replace(plan, joint_names=tuple(reversed(plan.joint_names)))


def not_solved(plan, robot):
    return replace(plan, status="timeout", reason="time limit", steps=(), displaced=())


def release_without_grasp(plan, robot):
    steps = list(plan.steps)
    del steps[GRASP:RELEASE]
    return replace(plan, steps=tuple(steps), displaced=())


MUTATIONS = [
    (gap, LAST, "continuity"),
    (wrong_start, WALK, "start"),
    (through_the_wall, LAST, "base_collision"),
    (object_on_the_wall, DISPLACE, "carried_object_collision"),
    (object_dropped_on_the_corridor, LAST, "base_collision"),
    (object_not_held, DISPLACE, "held_rigid"),
    (object_path_not_at_to, DISPLACE, "object_path"),
    (wrong_from, DISPLACE, "from_pose"),
    (beyond_a_joint_limit, RELEASE, "joint_limit"),
    (unbalanced, RELEASE, "balance"),
    (left_foot_lifted, RELEASE, "feet"),
    (arms_crossed, RELEASE, "self_collision"),
    (empty_trajectory, RELEASE, "trajectory"),
    (hand_off_the_grasp, GRASP, "grasp_point"),
    (goal_missed, LAST, "goal"),
    (displaced_wrong, None, "displaced"),
    (joint_names_wrong, None, "joint_names"),
    (not_solved, None, "status"),
    (release_without_grasp, 1, "holding"),
]


@pytest.mark.parametrize(("mutate", "step", "check"), MUTATIONS, ids=[m[0].__name__ for m in MUTATIONS])
def test_each_broken_invariant_is_found(plan, scene, robot, mutate, step, check):
    found = validate_plan(mutate(plan, robot), scene, robot=robot)
    assert isinstance(found, Violation), "the mutated plan was accepted"
    assert (found.step, found.check) == (step, check), str(found)
    assert found.message


def test_every_check_name_is_known():
    with pytest.raises(ValueError, match="unknown check"):
        Violation(0, "no_such_check", "")
    assert len(set(CHECKS)) == len(CHECKS)


def test_arms_through_fixed_geometry_are_found(plan, scene, robot):
    """The same plan in a scene with a post between the robot and the chair's backrest: the
    footprints stay clear of it, the forearms of the grasp do not."""
    post = FixedObject("post", Box((0.1, 0.5, 1.0)), Pose2D(2.65, 2.0, 0.0))
    found = validate_plan(plan, replace(scene, fixed=(*scene.fixed, post)), robot=robot)
    assert found is not None and (found.step, found.check) == (GRASP, "collision"), str(found)
    assert "post" in found.message
