"""Whole-body motion: every returned posture sequence is checked here independently of the
planner's own checks (limits, CoM margin, soles on the stance, collisions, joint steps), on
free-space reaches (straight line), a reach over a desk (RRT-Connect), the displacement
phases, each failure reason, and the determinism of a seeded process."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from dataclasses import replace

import numpy as np
import pytest

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot, polygon_margin
from envmanip_tamp.backends.whole_body_ik import IkSettings, solve_ik, standing_problem
from envmanip_tamp.samplers.base import Budget, Failure
from envmanip_tamp.samplers.motion_phases import (
    LIFT_HEIGHT,
    PRE_GRASP_DISTANCE,
    HeldObject,
    cartesian_motion,
    lift_motion,
    reach_motion,
    release_motion,
)
from envmanip_tamp.samplers.whole_body_ik import (
    HandWorldTarget,
    grasp_targets,
    hand_tasks,
    solve_grasp_posture,
)
from envmanip_tamp.samplers.whole_body_motion import (
    PostureSequence,
    check_posture,
    plan_whole_body_motion,
    posture_fault,
)
from envmanip_tamp.world.scene import load_scene
from envmanip_tamp.world.shapes import Pose2D
from tests.conftest import BUILTIN_TYPES, GEOMETRY, REPO

DESK_SCENE = REPO / "tests" / "fixtures" / "scenes" / "motion_desk.yaml"
DESK_STANCE = Pose2D(1.0, 1.0, 0.0)       # facing the desk's near face, 0.27 m ahead
BIN_STANCE = Pose2D(1.0, 2.2, 0.0)        # facing the trash box "bin", 0.40 m ahead
HAND_LINKS = frozenset({"RARM_LINK5", "RHAND_LINK0", "LARM_LINK5", "LHAND_LINK0"})
FREE_STANCE = Pose2D(-1.3, 0.4, 2.2)      # nothing around (outside the desk scene's room)
BUDGET = Budget(attempts=3, time_s=10.0)
STEP = 0.1


def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def to_world(stance: Pose2D, point, approach=None) -> tuple:
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    x, y, z = point
    position = (stance.x + c * x - s * y, stance.y + s * x + c * y, z)
    if approach is not None:
        ax, ay, az = approach
        approach = (c * ax - s * ay, s * ax + c * ay, az)
    return position, approach


def targets_at(stance: Pose2D, spec) -> list[HandWorldTarget]:
    return [HandWorldTarget(hand, *to_world(stance, point, approach)) for hand, point, approach in spec]


RIGHT_AHEAD = [("right", (0.35, -0.25, 0.9), (1.0, 0.0, 0.0))]
RIM = [("right", (0.3, -0.17, 0.38), (0.0, 1.0, 0.0)), ("left", (0.3, 0.17, 0.38), (0.0, -1.0, 0.0))]
OVER_DESK = [("right", (0.35, -0.25, 0.9), (1.0, 0.0, 0.0))]   # 0.15 m above the desk top


@pytest.fixture(scope="module")
def desk_scene():
    return load_scene(DESK_SCENE, movable_types=BUILTIN_TYPES, geometry_roots=(GEOMETRY.resolve(),))


@pytest.fixture(scope="module")
def robot(desk_scene) -> PinocchioRobot:
    return PinocchioRobot(desk_scene.robot)


@pytest.fixture(scope="module")
def world(desk_scene, robot) -> FclCollisionWorld:
    return FclCollisionWorld(desk_scene, robot)


def grasp_posture(robot, stance, spec, collides=None):
    return grasp_posture_for(robot, stance, targets_at(stance, spec), collides)


def grasp_posture_for(robot, stance, targets, collides=None):
    outcome = solve_grasp_posture(robot, stance, targets, rng=rng(),
                                  budget=Budget(attempts=10, time_s=5.0), collides=collides)
    assert outcome.ok, str(outcome)
    return outcome.value


def assert_sequence_ok(robot: PinocchioRobot, sequence: PostureSequence, stance: Pose2D,
                       collides=None, step: float = STEP) -> None:
    """Limits, balance (>= 2 cm), soles on the stance (< 1 mm, level), no collision, steps."""
    q_all = sequence.configurations()
    assert q_all.shape == (len(sequence), robot.nq)
    np.testing.assert_array_equal(sequence.joints(), q_all[:, 7:])
    lower, upper = robot.joint_limits()
    nominal = robot.nominal_configuration(stance.as_tuple())
    polygon = robot.support_polygon(nominal)
    stance_soles = robot.foot_sole_poses(nominal)
    for i, q in enumerate(q_all):
        assert np.all(q[7:] >= lower - 1e-9) and np.all(q[7:] <= upper + 1e-9), i
        assert polygon_margin(polygon, robot.com(q)[:2]) >= 0.02, i
        for side, pose in robot.foot_sole_poses(q).items():
            assert np.linalg.norm(pose.translation - stance_soles[side].translation) < 1e-3, (i, side)
            assert pose.rotation[2, 2] > math.cos(1e-3), (i, side)          # level
            assert np.abs(pose.rotation - stance_soles[side].rotation).max() < 2e-3, (i, side)
        if collides is not None:
            assert not collides(q), (i, collides(q))
    if len(q_all) > 1:
        assert np.abs(np.diff(q_all[:, 7:], axis=0)).max() <= step + 1e-12


# --- straight lines in free space ------------------------------------------------------------

@pytest.mark.parametrize("spec", [RIGHT_AHEAD, RIM], ids=["right hand ahead", "crouch to a rim"])
def test_straight_motion_in_free_space(robot, spec):
    grasp = grasp_posture(robot, FREE_STANCE, spec)
    start = robot.nominal_configuration(FREE_STANCE.as_tuple())
    outcome = plan_whole_body_motion(robot, FREE_STANCE, start, grasp.configuration(), rng=rng(),
                                     budget=BUDGET)
    assert outcome.ok, str(outcome)
    sequence = outcome.value
    assert sequence.method == "straight"
    assert sequence.q[0] == tuple(start) and sequence.q[-1] == grasp.q
    assert len(sequence) >= 3
    assert_sequence_ok(robot, sequence, FREE_STANCE)
    assert sequence.max_joint_step() <= STEP


def test_smaller_steps_are_respected(robot):
    grasp = grasp_posture(robot, FREE_STANCE, RIGHT_AHEAD)
    start = robot.nominal_configuration(FREE_STANCE.as_tuple())
    coarse = plan_whole_body_motion(robot, FREE_STANCE, start, grasp.configuration(), rng=rng(),
                                    budget=BUDGET).value
    fine = plan_whole_body_motion(robot, FREE_STANCE, start, grasp.configuration(), rng=rng(),
                                  budget=BUDGET, max_step_rad=0.03).value
    assert len(fine) > 2 * len(coarse)
    assert_sequence_ok(robot, fine, FREE_STANCE, step=0.03)


# --- an obstacle: RRT-Connect ----------------------------------------------------------------

def test_reach_over_a_desk_needs_planning_and_avoids_it(robot, world):
    grasp = grasp_posture(robot, DESK_STANCE, OVER_DESK, world.robot_collisions)
    start = robot.nominal_configuration(DESK_STANCE.as_tuple())
    # The straight line is blocked: the same call without collisions goes straight through.
    free = plan_whole_body_motion(robot, DESK_STANCE, start, grasp.configuration(), rng=rng(),
                                  budget=BUDGET).value
    assert free.method == "straight"
    assert any(world.robot_collisions(q) == ["desk"] for q in free.configurations())

    valid = lambda q: not world.robot_collisions(q)
    outcome = plan_whole_body_motion(robot, DESK_STANCE, start, grasp.configuration(),
                                     valid=valid, rng=rng(), budget=BUDGET)
    assert outcome.ok, str(outcome)
    sequence = outcome.value
    assert sequence.method == "rrtconnect"
    assert sequence.q[0] == tuple(start) and sequence.q[-1] == grasp.q
    assert_sequence_ok(robot, sequence, DESK_STANCE, collides=world.robot_collisions)


def test_reach_motion_ends_with_a_straight_approach(robot, world):
    targets = targets_at(DESK_STANCE, OVER_DESK)
    grasp = grasp_posture(robot, DESK_STANCE, OVER_DESK, world.robot_collisions)
    outcome = reach_motion(robot, DESK_STANCE, grasp, targets,
                           valid=lambda q: not world.robot_collisions(q), rng=rng(), budget=BUDGET)
    assert outcome.ok, str(outcome)
    sequence = outcome.value
    assert sequence.method == "rrtconnect+cartesian"
    assert sequence.q[0] == tuple(robot.nominal_configuration(DESK_STANCE.as_tuple()))
    assert sequence.q[-1] == grasp.q
    assert_sequence_ok(robot, sequence, DESK_STANCE, collides=world.robot_collisions)
    # The last postures carry the hand along its approach, from 8 cm back to the grasp point.
    goal = np.array(targets[0].position)
    approach = np.array(targets[0].approach)
    hand = np.array([robot.hand_poses(q)["right"].translation for q in sequence.configurations()])
    along = (hand - goal) @ approach
    off_line = np.linalg.norm((hand - goal) - along[:, None] * approach, axis=1)
    on_line = off_line < 0.006
    first = len(hand) - int(np.argmin(on_line[::-1])) if not on_line.all() else 0
    first += int(np.argmax(along[first:] >= -PRE_GRASP_DISTANCE - 0.006))
    assert len(hand) - first >= 5                             # 1 cm waypoints over 8 cm
    assert along[first] == pytest.approx(-PRE_GRASP_DISTANCE, abs=0.006)
    assert np.all(np.diff(along[first:]) > 0.0)               # moving in, never back


# --- the other phases ------------------------------------------------------------------------

def test_lift_keeps_the_hands_apart_as_the_grip_does(robot):
    targets = targets_at(FREE_STANCE, RIM)
    grasp = grasp_posture(robot, FREE_STANCE, RIM)
    lift = lift_motion(robot, FREE_STANCE, grasp, targets, rng=rng(), budget=BUDGET)
    assert lift.ok, str(lift)
    assert lift.value.method == "cartesian" and lift.value.q[0] == grasp.q
    assert_sequence_ok(robot, lift.value, FREE_STANCE)
    hands = [robot.hand_poses(q) for q in lift.value.configurations()]
    rise = [h["right"].translation[2] - hands[0]["right"].translation[2] for h in hands]
    assert rise[-1] == pytest.approx(LIFT_HEIGHT, abs=0.006)
    assert np.all(np.diff(rise) > -0.003)
    gap = [np.linalg.norm(h["right"].translation - h["left"].translation) for h in hands]
    assert max(gap) - min(gap) < 0.008                       # the hands hold the rim's width


def test_trash_box_reach_lift_put_down_and_release(robot, world, desk_scene):
    """The phases of a lift-mode displacement at one stance, the box carried in the lift."""
    box = desk_scene.movable_named("bin")
    targets = grasp_targets(box.type.grasps[0], box.pose)

    def collides(q):   # the hands may touch the box they grasp
        return [pair for pair in world.robot_link_collisions(q)
                if not (pair[1] == "bin" and pair[0] in HAND_LINKS)]

    def valid(q):
        return not collides(q)

    grasp = grasp_posture_for(robot, BIN_STANCE, targets, collides)
    reach = reach_motion(robot, BIN_STANCE, grasp, targets, valid=valid, rng=rng(), budget=BUDGET)
    assert reach.ok, str(reach)
    held = HeldObject.grasped(robot, grasp.configuration(), ("right", "left"),
                              (box.pose.x, box.pose.y, 0.0), box.pose.yaw)
    position, quaternion = held.pose(robot, grasp.configuration())
    assert position == pytest.approx((box.pose.x, box.pose.y, 0.0))
    assert quaternion == pytest.approx((0.0, 0.0, 0.0, 1.0))
    with world.saved():
        def carried(q):
            world.set_object_transform("bin", *held.pose(robot, q))
            return valid(q)

        lift = lift_motion(robot, BIN_STANCE, grasp, targets, valid=carried, rng=rng(),
                           budget=BUDGET)
        assert lift.ok, str(lift)
        for q in lift.value.configurations():
            assert carried(q)
        (x, y, z), _ = held.pose(robot, np.array(lift.value.q[-1]))
        assert (x, y) == pytest.approx((box.pose.x, box.pose.y), abs=0.005)
        assert z == pytest.approx(LIFT_HEIGHT, abs=0.005)
        # A low shelf over the box: the carried box may not rise above 5 cm.
        shelf = lift_motion(robot, BIN_STANCE, grasp, targets, rng=rng(), budget=BUDGET,
                            valid=lambda q: carried(q) and held.pose(robot, q)[0][2] < 0.05)
        assert shelf.failure is Failure.COLLISION and "of the hand motion" in shelf.detail
    assert world.object_pose("bin") == box.pose
    release = release_motion(robot, BIN_STANCE, grasp, targets, valid=valid, rng=rng(),
                             budget=BUDGET)
    assert release.ok, str(release)
    assert release.value.q[-1] == tuple(robot.nominal_configuration(BIN_STANCE.as_tuple()))
    whole = reach.value.then(lift.value).then(lift.value.reversed()).then(release.value)
    assert whole.q[0] == whole.q[-1]
    assert_sequence_ok(robot, whole, BIN_STANCE, collides=collides)


def test_sequences_join_and_reverse(robot):
    grasp = grasp_posture(robot, FREE_STANCE, RIGHT_AHEAD)
    start = robot.nominal_configuration(FREE_STANCE.as_tuple())
    there = plan_whole_body_motion(robot, FREE_STANCE, start, grasp.configuration(), rng=rng(),
                                   budget=BUDGET).value
    back = there.reversed()
    assert back.q[0] == there.q[-1] and back.q[-1] == there.q[0]
    round_trip = there.then(back)
    assert len(round_trip) == 2 * len(there) - 1 and round_trip.method == "straight+straight"
    with pytest.raises(ValueError, match="does not begin"):
        there.then(there)
    with pytest.raises(ValueError, match="at least one"):
        PostureSequence((), "straight")


# --- checking postures -----------------------------------------------------------------------

def test_check_posture_names_what_is_wrong(robot):
    stance = FREE_STANCE
    q = robot.nominal_configuration(stance.as_tuple())
    assert check_posture(robot, q, stance) is None
    k = robot.joint_names.index("RARM_JOINT3")
    bent = q.copy()
    bent[7 + k] = 0.3                                         # the elbow bends backwards
    assert posture_fault(robot, bent, stance).failure is Failure.JOINT_LIMIT
    assert "RARM_JOINT3" in check_posture(robot, bent, stance)
    shifted = robot.nominal_configuration((stance.x + 0.01, stance.y, stance.yaw))
    assert check_posture(robot, shifted, stance).startswith("unbalanced: right sole 10.0 mm")
    leaning = q.copy()
    leaning[7 + robot.joint_names.index("LLEG_JOINT2")] -= 0.3   # one hip: a foot off the floor
    assert "sole" in check_posture(robot, leaning, stance)
    assert check_posture(robot, q, stance, valid=lambda _: False) == "collision: in collision"
    assert posture_fault(robot, q[:-1], stance).failure is Failure.NO_CANDIDATE


def test_check_posture_detects_a_com_outside_the_margin(robot):
    """A posture leaning forward at the hips, soles on the floor, found by the IK with
    balance relaxed (hands far ahead and low)."""
    stance = FREE_STANCE
    targets = targets_at(stance, [("right", (0.9, -0.2, 0.3), None), ("left", (0.9, 0.2, 0.3), None)])
    problem = standing_problem(robot, stance.as_tuple(), hand_tasks(robot, targets))
    result = solve_ik(robot, problem, problem.nominal, replace(IkSettings(), enforce_balance=False,
                                                                 max_iterations=60))
    assert robot.com_margin(result.q) < 0.02
    assert check_posture(robot, result.q, stance).startswith("unbalanced: CoM")


# --- failures --------------------------------------------------------------------------------

def test_invalid_start_and_goal_are_reported(robot):
    grasp = grasp_posture(robot, FREE_STANCE, RIGHT_AHEAD)
    start = robot.nominal_configuration(FREE_STANCE.as_tuple())
    bad = start.copy()
    bad[7 + robot.joint_names.index("RARM_JOINT3")] = 0.3
    outcome = plan_whole_body_motion(robot, FREE_STANCE, bad, grasp.configuration(), rng=rng(),
                                     budget=BUDGET)
    assert outcome.failure is Failure.JOINT_LIMIT
    assert outcome.detail.startswith("start posture: RARM_JOINT3")
    goal = grasp.configuration()
    blocked = lambda q: not np.allclose(q, goal)
    outcome = plan_whole_body_motion(robot, FREE_STANCE, start, goal, valid=blocked, rng=rng(),
                                     budget=BUDGET)
    assert outcome.failure is Failure.COLLISION
    assert outcome.detail == "goal posture: in collision"


def test_budget_and_no_path_are_reported(robot, world):
    grasp = grasp_posture(robot, DESK_STANCE, OVER_DESK, world.robot_collisions)
    start = robot.nominal_configuration(DESK_STANCE.as_tuple())
    valid = lambda q: not world.robot_collisions(q)
    no_round = plan_whole_body_motion(robot, DESK_STANCE, start, grasp.configuration(),
                                      valid=valid, rng=rng(), budget=Budget(attempts=0, time_s=5.0))
    assert no_round.failure is Failure.BUDGET
    assert no_round.detail.startswith("straight line: ") and "collision" in no_round.detail
    assert no_round.detail.endswith("no time or planning round left")
    no_time = plan_whole_body_motion(robot, DESK_STANCE, start, grasp.configuration(),
                                     valid=valid, rng=rng(), budget=Budget(attempts=3, time_s=0.0))
    assert no_time.failure is Failure.BUDGET
    # A wall no arm can pass: the right hand may never cross x = 0.2 m ahead of the stance.
    def walled(q):
        return valid(q) and abs(robot.hand_poses(q)["right"].translation[0] - 1.2) > 0.05
    blocked = plan_whole_body_motion(robot, DESK_STANCE, start, grasp.configuration(),
                                     valid=walled, rng=rng(), budget=Budget(attempts=3, time_s=0.5))
    assert blocked.failure is Failure.NO_PATH
    assert "RRT-Connect: no path in" in blocked.detail


def test_cartesian_motion_reports_where_it_fails(robot):
    targets = targets_at(FREE_STANCE, RIGHT_AHEAD)
    grasp = grasp_posture(robot, FREE_STANCE, RIGHT_AHEAD)
    start = grasp.configuration()
    far = cartesian_motion(robot, FREE_STANCE, start, targets, {"right": to_world(
        Pose2D(0, 0, FREE_STANCE.yaw), (1.0, 0.0, 0.0))[0]}, budget=BUDGET)
    assert far.failure is Failure.UNREACHABLE
    assert "of the hand motion" in far.detail
    ceiling = cartesian_motion(robot, FREE_STANCE, start, targets, {"right": (0.0, 0.0, 0.1)},
                               valid=lambda q: robot.hand_poses(q)["right"].translation[2] < 0.95,
                               budget=BUDGET)
    assert ceiling.failure is Failure.COLLISION
    with pytest.raises(ValueError, match="without a target"):
        cartesian_motion(robot, FREE_STANCE, start, targets, {"left": (0, 0, 0.1)}, budget=BUDGET)


# --- determinism -----------------------------------------------------------------------------

DETERMINISM_SCRIPT = textwrap.dedent("""
    import hashlib, json, sys
    import numpy as np
    from envmanip_tamp.backends.ompl_planning import seed_ompl
    seed_ompl(11)
    from pathlib import Path
    from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
    from envmanip_tamp.samplers.base import Budget
    from envmanip_tamp.samplers.whole_body_ik import HandWorldTarget, solve_grasp_posture
    from envmanip_tamp.samplers.motion_phases import reach_motion
    from envmanip_tamp.world.scene import load_scene
    from envmanip_tamp.world.shapes import Pose2D
    geometry = Path(sys.argv[2]).resolve()
    scene = load_scene(Path(sys.argv[1]), movable_types={"chair", "trash_box", "box", "table"},
                       geometry_roots=(geometry,))
    robot = PinocchioRobot(scene.robot)
    world = FclCollisionWorld(scene, robot)
    stance = Pose2D(1.0, 1.0, 0.0)
    targets = [HandWorldTarget("right", (1.35, 0.75, 0.9), (1.0, 0.0, 0.0))]
    digests = []
    for _ in range(2):
        grasp = solve_grasp_posture(robot, stance, targets, rng=np.random.default_rng(4),
                                    budget=Budget(10, 5.0), collides=world.robot_collisions).value
        out = reach_motion(robot, stance, grasp, targets, valid=lambda q: not world.robot_collisions(q),
                           rng=np.random.default_rng(4), budget=Budget(3, 20.0))
        digests.append([out.value.method, len(out.value),
                        hashlib.sha256(out.value.configurations().tobytes()).hexdigest()])
    print(json.dumps(digests))
""")


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_same_seed_same_motion_in_a_fresh_process():
    """Two fresh processes seeded alike plan the same two motions (the second call differs
    from the first only because OMPL's stream has moved on)."""
    runs = []
    for _ in range(2):
        done = subprocess.run([sys.executable, "-c", DETERMINISM_SCRIPT, str(DESK_SCENE),
                               str(GEOMETRY)], capture_output=True, text=True, cwd=REPO,
                              timeout=120, check=True)
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    assert runs[0] == runs[1]
    assert all(method == "rrtconnect+cartesian" for method, _, _ in runs[0])
