"""Whole-body IK: the QP's pieces, its Jacobians against finite differences, the postures it
returns (checked independently with the robot model), and each failure reason on a case built
for it."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import scipy.sparse as sp

from envmanip_tamp.backends import ik_qp
from envmanip_tamp.backends import whole_body_ik as ik
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.samplers.base import Budget, Failure
from envmanip_tamp.samplers.whole_body_ik import (
    HandWorldTarget,
    Posture,
    grasp_targets,
    hand_tasks,
    solve_grasp_posture,
)
from envmanip_tamp.world.object_types import GraspSpec, HandTarget
from envmanip_tamp.world.robot import load_robot_description
from envmanip_tamp.world.shapes import Pose2D

GEOMETRY = Path(__file__).resolve().parents[2] / "geometry"
BUDGET = Budget(attempts=6, time_s=2.0)
EPS = 1e-6

# Targets in the stance frame (m): the hand, its grasp point and approach direction.
REACHABLE = {
    "right in front": [("right", (0.35, -0.25, 0.9), (1.0, 0.0, 0.0))],
    "left low": [("left", (0.4, 0.1, 0.5), None)],
    "chair backrest": [("right", (0.3, -0.15, 0.88), (1.0, 0.0, 0.0)),
                       ("left", (0.3, 0.15, 0.88), (1.0, 0.0, 0.0))],
    "trash box rim": [("right", (0.3, -0.17, 0.38), (0.0, 1.0, 0.0)),
                      ("left", (0.3, 0.17, 0.38), (0.0, -1.0, 0.0))],
}
FAR_AWAY = (2.0, -0.25, 0.9)          # 2 m ahead: beyond any arm and body
LEANING = (1.0, -0.25, 0.1)           # low and far ahead: reachable only by toppling forward
BEHIND_THE_BACK = (-0.5, 0.7, 0.0)    # right hand on the floor behind the left heel


@pytest.fixture(scope="module")
def robot() -> PinocchioRobot:
    description = load_robot_description(GEOMETRY / "robots" / "hrp2.yaml",
                                         allowed_roots=[GEOMETRY])
    return PinocchioRobot(description)


def world_targets(spec, stance: Pose2D) -> list[HandWorldTarget]:
    """Targets given in the stance frame, moved into the world."""
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    targets = []
    for hand, (x, y, z), approach in spec:
        position = (stance.x + c * x - s * y, stance.y + s * x + c * y, z)
        if approach is not None:
            ax, ay, az = approach
            approach = (c * ax - s * ay, s * ax + c * ay, az)
        targets.append(HandWorldTarget(hand, position, approach))
    return targets


def random_configuration(robot: PinocchioRobot, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lower, upper = robot.joint_limits()
    q = robot.configuration((0.2, -0.1, 0.3), rng.uniform(lower, upper))
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(*rng.uniform(-0.3, 0.3, 3))).coeffs()
    return q


def directional(f, robot: PinocchioRobot, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Central finite difference of ``f`` along the tangent direction ``v``."""
    plus = np.asarray(f(pin.integrate(robot.model, q, EPS * v)))
    minus = np.asarray(f(pin.integrate(robot.model, q, -EPS * v)))
    return (plus - minus) / (2 * EPS)


def two_hand_problem(robot: PinocchioRobot) -> ik.IkProblem:
    targets = world_targets(REACHABLE["chair backrest"], Pose2D(0.0, 0.0, 0.0))
    return ik.standing_problem(robot, (0.0, 0.0, 0.0), hand_tasks(robot, targets))


# --- the QP --------------------------------------------------------------------------------

def test_qp_pieces_are_inspectable(robot):
    problem = two_hand_problem(robot)
    q = robot.nominal_configuration()
    frames = [t.frame for t in problem.hands] + list(problem.soles)
    kin = ik.kinematics(robot, q, frames, problem.soles)
    qp = ik.build_ik_qp(robot, problem, kin)
    n = len(problem.variables)
    assert n == qp.n and 6 < n < robot.nv  # head and grippers are not moved
    assert qp.P.format == "csc" and qp.A.format == "csc"
    assert qp.P.shape == (n, n) and qp.q.shape == (n,)
    assert sp.tril(qp.P, k=-1).nnz == 0  # upper-triangular storage
    full = qp.dense_P()
    assert np.allclose(full, full.T)
    assert np.linalg.eigvalsh(full).min() > 0.0  # damping makes it positive definite
    m = qp.A.shape[0]
    assert qp.A.shape == (m, n) and qp.b.shape == (m,)
    assert [c.kind for c in qp.cones] == ["zero", "nonneg"]
    assert sum(c.dim for c in qp.cones) == m
    assert qp.rows["soles"] == slice(0, 12) and qp.cones[0].dim == 12
    assert qp.rows["balance"].stop - qp.rows["balance"].start == len(problem.polygon)
    box = qp.A[qp.rows["box"]].toarray()
    assert np.array_equal(box, np.vstack([np.eye(n), -np.eye(n)]))
    assert np.all(qp.lower <= 0.0) and np.all(qp.upper >= 0.0)
    # The sole rows are the soles' Jacobians restricted to the variables.
    soles = np.vstack([kin.jacobians[f][:, problem.variables] for f in problem.soles])
    assert np.allclose(qp.A[qp.rows["soles"]].toarray(), soles)

    solution = ik.solve_qp(qp)
    assert solution.status == "Solved"
    x = solution.x
    assert np.allclose(qp.A[:12] @ x, qp.b[:12], atol=1e-6)
    assert np.all(qp.A[12:] @ x <= qp.b[12:] + 1e-6)
    assert qp.step(x, robot.nv)[problem.variables] == pytest.approx(x)


@pytest.mark.parametrize("radius", [1.0, 0.02])
def test_a_qp_whose_box_does_not_bind_is_solved_by_one_linear_solve_as_clarabel_solves_it(robot, radius):
    """Without balance rows (the walking IK), a step that stays inside the box is the optimum
    of the cost under the sole rows alone; a box that binds (a tiny trust region) is left to
    clarabel, and both answers keep every constraint."""
    problem = two_hand_problem(robot)
    frames = [t.frame for t in problem.hands] + list(problem.soles)
    kin = ik.kinematics(robot, robot.nominal_configuration(), frames, problem.soles)  # soles on target
    # hands asked 1 cm off where they are: a small step, as a walking sample's
    problem = problem.retargeted(hands=tuple(replace(t, position=tuple(kin.placements[t.frame].translation
                                                                        + [0.01, 0.0, 0.0]), approach=None)
                                              for t in problem.hands))
    settings = ik.IkSettings(enforce_balance=False)
    qp = ik.build_ik_qp(robot, problem, kin, settings, radius=radius)
    assert set(qp.rows) == {"soles", "box"}
    fast = ik_qp._inside_the_box(qp)
    reference = ik.solve_qp(replace(qp, lower=None))  # clarabel's
    assert reference.status == "Solved"
    if radius == 1.0:
        # the exact optimum: clarabel's, to its 1e-6 duality gap (its x may differ where the cost is flat)
        assert fast is not None
        hessian = qp.dense_P()

        def cost(x):
            return 0.5 * x @ hessian @ x + qp.q @ x

        assert cost(fast.x) <= cost(reference.x) + 1e-9
        assert cost(fast.x) == pytest.approx(cost(reference.x), abs=1e-6)
        assert np.allclose(qp.A[qp.rows["soles"]] @ fast.x, qp.b[qp.rows["soles"]], atol=1e-9)
    else:
        assert fast is None  # the trust region binds
    x = ik.solve_qp(qp).x
    assert np.allclose(qp.A[qp.rows["soles"]] @ x, qp.b[qp.rows["soles"]], atol=1e-6)
    assert np.all(x >= qp.lower - 1e-6) and np.all(x <= qp.upper + 1e-6)
    # with balance rows the fast path is never taken
    balanced = ik.build_ik_qp(robot, problem, kin, ik.IkSettings(), radius=radius)
    assert ik_qp._inside_the_box(balanced) is None


def test_a_kept_solver_gives_the_same_steps(robot):
    """Every QP of a problem has one sparsity pattern, so the solver is updated in place."""
    problem = two_hand_problem(robot)
    frames = [t.frame for t in problem.hands] + list(problem.soles)
    first = ik.build_ik_qp(robot, problem, ik.kinematics(robot, robot.nominal_configuration(),
                                                         frames, problem.soles))
    second = ik.build_ik_qp(robot, problem, ik.kinematics(robot, random_configuration(robot, 9),
                                                          frames, problem.soles), radius=0.5)
    assert np.array_equal(first.A.indices, second.A.indices)
    assert np.array_equal(first.P.indptr, second.P.indptr)
    workspace = ik.QpWorkspace()
    ik.solve_qp(first, workspace)
    kept = workspace.solver
    updated = ik.solve_qp(second, workspace)
    assert workspace.solver is kept
    assert updated.x == pytest.approx(ik.solve_qp(second).x, abs=1e-6)


def test_a_retargeted_problem_shares_its_derived_fields_and_solves_like_a_new_one(robot):
    problem = two_hand_problem(robot)
    moved = tuple(replace(t, position=tuple(np.asarray(t.position) + [0.0, 0.0, 0.05])) for t in problem.hands)
    nominal = random_configuration(robot, 4)
    again = problem.retargeted(hands=moved, nominal=nominal)
    assert again.hands == moved and again.nominal is nominal and problem.hands != moved
    assert again.normals is problem.normals and again.layout(True) is problem.layout(True)
    fresh = ik.IkProblem(moved, problem.soles, problem.polygon, nominal, problem.variables, problem.legs,
                         problem.structure)
    seed = robot.nominal_configuration()
    workspace = ik.QpWorkspace()
    kept = ik.solve_ik(robot, again, seed, workspace=workspace)
    assert kept.q == pytest.approx(ik.solve_ik(robot, fresh, seed).q, abs=1e-6)
    assert ik.solve_ik(robot, again, seed, workspace=workspace).q == pytest.approx(kept.q, abs=1e-6)
    with pytest.raises(ValueError):
        problem.retargeted(hands=moved[:1])


def test_infeasible_qp_reports_status(robot):
    qp = ik.IkQP(P=sp.csc_matrix(np.eye(1)), q=np.zeros(1),
                 A=sp.csc_matrix(np.array([[1.0], [-1.0]])), b=np.array([-1.0, -1.0]),
                 cones=(ik.Cone("nonneg", 2),))
    solution = ik.solve_qp(qp)  # x <= -1 and x >= 1
    assert solution.x is None and "Infeasible" in solution.status


@pytest.mark.parametrize("seed", [1, 2])
def test_hand_and_sole_jacobians_match_finite_differences(robot, seed):
    q = random_configuration(robot, seed)
    frames = ["right_tool", "left_tool", "right_sole", "left_sole"]
    kin = ik.kinematics(robot, q, frames)
    rng = np.random.default_rng(seed)
    for _ in range(3):
        v = rng.normal(size=robot.nv)
        for frame in frames:
            moved = directional(lambda c, frame=frame: robot.frame_placement(c, frame).translation, robot, q, v)
            assert kin.jacobians[frame][:3] @ v == pytest.approx(moved, abs=1e-6), frame


def test_sole_rows_match_finite_differences(robot):
    """At the stance the sole error is 0; its derivative is the sole Jacobian (6 rows)."""
    problem = two_hand_problem(robot)
    q = robot.nominal_configuration()
    kin = ik.kinematics(robot, q, list(problem.soles), problem.soles)
    v = np.random.default_rng(4).normal(size=robot.nv)
    for frame, target in problem.soles.items():
        moved = directional(lambda c, frame=frame, target=target: ik.sole_error(robot.frame_placement(c, frame), target),
                            robot, q, v)
        assert kin.jacobians[frame] @ v == pytest.approx(moved, abs=1e-6), frame


@pytest.mark.parametrize("seed", [3, 4])
def test_approach_axis_jacobian_matches_finite_differences(robot, seed):
    q = random_configuration(robot, seed)
    axis = robot.description.hands["right"].approach
    kin = ik.kinematics(robot, q, ["right_tool"])
    placement, jacobian = kin.placements["right_tool"], kin.jacobians["right_tool"]
    axis_jacobian = ik.approach_axis_jacobian(placement, jacobian, axis)
    target = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    rows, r, angle = ik.approach_rows(placement, jacobian, axis, target)
    a = ik.approach_axis(placement, axis)
    assert rows.shape == (2, robot.nv) and r.shape == (2,)
    assert angle == pytest.approx(math.acos(a @ target))
    rng = np.random.default_rng(seed)
    for _ in range(3):
        v = rng.normal(size=robot.nv)
        moved = directional(lambda c: ik.approach_axis(robot.frame_placement(c, "right_tool"),
                                                       axis), robot, q, v)
        assert axis_jacobian @ v == pytest.approx(moved, abs=1e-6)
        # The 2 rows are the rotation about the two axes orthogonal to a: a x da.
        basis = np.linalg.svd(np.eye(3) - np.outer(a, a))[0][:, :2]
        assert np.linalg.norm(rows @ v) == pytest.approx(np.linalg.norm(basis.T @ np.cross(a, moved)),
                                                         abs=1e-6)
        # r / angle is the direction that closes the angle: d(angle) = -(r/angle) . (rows v).
        turned = directional(lambda c: math.acos(np.clip(ik.approach_axis(
            robot.frame_placement(c, "right_tool"), axis) @ target, -1, 1)), robot, q, v)
        assert turned == pytest.approx(-(r / angle) @ (rows @ v), abs=1e-6)
    # Turning about the approach axis itself changes nothing.
    about_axis = np.linalg.lstsq(jacobian[3:], a, rcond=None)[0]
    assert rows @ about_axis == pytest.approx(np.zeros(2), abs=1e-9)


def test_com_rows_match_finite_differences(robot):
    problem = two_hand_problem(robot)
    q = random_configuration(robot, 5)
    frames = [t.frame for t in problem.hands] + list(problem.soles)
    kin = ik.kinematics(robot, q, frames, problem.soles)
    qp = ik.build_ik_qp(robot, problem, kin)
    rows = qp.A[qp.rows["balance"]].toarray()       # -n_i . J_com,xy on the variables
    v = np.zeros(robot.nv)
    v[problem.variables] = np.random.default_rng(5).normal(size=len(problem.variables))
    moved = directional(lambda c: robot.com(c)[:2], robot, q, v)
    assert kin.com_jacobian[:2] @ v == pytest.approx(moved, abs=1e-6)
    assert rows @ v[problem.variables] == pytest.approx(-problem.normals @ moved, abs=1e-6)


def test_polygon_halfplanes():
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    normals, offsets = ik.polygon_halfplanes(square)
    inside = np.array([1.0, 0.25])
    assert np.all(normals @ inside - offsets > 0)
    assert (normals @ inside - offsets).min() == pytest.approx(0.25)
    assert np.all(normals @ np.array([3.0, 0.5]) - offsets <= [np.inf, -1.0 + 1e-12, np.inf, np.inf])


# --- postures ------------------------------------------------------------------------------

def check_posture(robot: PinocchioRobot, posture: Posture, stance: Pose2D,
                  targets: list[HandWorldTarget]) -> None:
    """Every property promised, checked with the robot model rather than the solver."""
    q = posture.configuration()
    hands = robot.hand_poses(q)
    for target in targets:
        pose = hands[target.hand]
        assert np.linalg.norm(pose.translation - target.position) < 0.005, target.hand
        if target.approach is not None:
            axis = pose.rotation @ np.array(robot.description.hands[target.hand].approach)
            assert math.acos(min(1.0, axis @ np.array(target.approach))) < 0.15, target.hand
    standing = robot.foot_sole_poses(robot.nominal_configuration(stance.as_tuple()))
    for side, pose in robot.foot_sole_poses(q).items():
        assert np.linalg.norm(pose.translation - standing[side].translation) < 0.001, side
        assert pose.rotation[:, 2] @ np.array([0.0, 0.0, 1.0]) > math.cos(0.001), side  # level
    assert robot.com_margin(q) >= 0.02
    assert posture.com_margin == pytest.approx(robot.com_margin(q), abs=1e-9)
    lower, upper = robot.joint_limits()
    assert np.all(q[7:] >= lower) and np.all(q[7:] <= upper)
    assert np.linalg.norm(q[3:7]) == pytest.approx(1.0)


@pytest.mark.parametrize("case", sorted(REACHABLE))
@pytest.mark.parametrize("stance", [Pose2D(0.0, 0.0, 0.0), Pose2D(1.0, -2.0, 0.7)],
                         ids=["origin", "turned"])
def test_solved_postures_meet_targets_balance_and_limits(robot, case, stance):
    targets = world_targets(REACHABLE[case], stance)
    outcome = solve_grasp_posture(robot, stance, targets, rng=np.random.default_rng(0),
                                  budget=BUDGET)
    assert outcome.ok, outcome
    check_posture(robot, outcome.value, stance, targets)
    assert set(outcome.value.hand_errors) == {t.hand for t in targets}


def test_untasked_joints_keep_the_seed(robot):
    stance = Pose2D(0.0, 0.0, 0.0)
    seed = robot.nominal_configuration()
    seed[7 + robot.joint_names.index("HEAD_JOINT0")] = 0.3
    seed[7 + robot.joint_names.index("LARM_JOINT0")] = -0.5
    targets = world_targets(REACHABLE["right in front"], stance)
    outcome = solve_grasp_posture(robot, stance, targets, rng=np.random.default_rng(0),
                                  budget=BUDGET, seed_q=seed)
    assert outcome.ok
    joints = robot.joint_positions(outcome.value.configuration())
    assert joints["HEAD_JOINT0"] == 0.3 and joints["LARM_JOINT0"] == -0.5


def test_same_seed_same_posture(robot):
    """Restarts draw from the generator only: a collides check that rejects the first two
    postures forces them, and two runs with the same seed agree exactly."""
    stance = Pose2D(0.5, 0.5, -0.4)
    targets = world_targets(REACHABLE["chair backrest"], stance)

    def run(seed: int) -> Posture:
        calls = []

        def collides(q):
            calls.append(q)
            return ["chair"] if len(calls) <= 2 else []

        outcome = solve_grasp_posture(robot, stance, targets, rng=np.random.default_rng(seed),
                                      budget=BUDGET, collides=collides)
        assert outcome.ok and len(calls) == 3
        return outcome.value

    first, again, other = run(7), run(7), run(8)
    assert first.q == again.q
    assert first.q != other.q
    check_posture(robot, first, stance, targets)


# --- failure reasons -----------------------------------------------------------------------

def fail(robot, hand, point, **kwargs):
    stance = Pose2D(0.0, 0.0, 0.0)
    targets = [HandWorldTarget(hand, point)]
    return solve_grasp_posture(robot, stance, targets, rng=np.random.default_rng(0),
                               budget=BUDGET, **kwargs)


def relaxed(robot, hand, point, **relax) -> ik.IkResult:
    tasks = [ik.HandTask(robot.tool_frame(hand), point)]
    problem = ik.standing_problem(robot, (0.0, 0.0, 0.0), tasks)
    return ik.solve_ik(robot, problem, problem.nominal, replace(ik.IkSettings(), **relax))


def test_target_two_metres_away_is_unreachable(robot):
    outcome = fail(robot, "right", FAR_AWAY)
    assert outcome.failure is Failure.UNREACHABLE
    assert "right hand" in outcome.detail
    assert not relaxed(robot, "right", FAR_AWAY, enforce_limits=False,
                       enforce_balance=False).success


def test_target_far_ahead_and_low_is_unbalanced(robot):
    outcome = fail(robot, "right", LEANING)
    assert outcome.failure is Failure.UNBALANCED
    leaning = relaxed(robot, "right", LEANING, enforce_balance=False)
    assert leaning.success and leaning.com_margin < 0.02  # within reach, if it could topple


def test_target_behind_the_back_is_a_joint_limit(robot):
    outcome = fail(robot, "right", BEHIND_THE_BACK)
    assert outcome.failure is Failure.JOINT_LIMIT
    bending = relaxed(robot, "right", BEHIND_THE_BACK, enforce_limits=False)
    assert bending.success
    lower, upper = robot.joint_limits()
    assert np.any(bending.q[7:] < lower - 1e-6) or np.any(bending.q[7:] > upper + 1e-6)


def test_colliding_postures_are_a_collision(robot):
    seen = []

    def collides(q):
        seen.append(q.copy())
        return ["cupboard", "self: RARM_LINK3-CHEST_LINK1"]

    stance = Pose2D(0.0, 0.0, 0.0)
    targets = world_targets(REACHABLE["right in front"], stance)
    outcome = solve_grasp_posture(robot, stance, targets, rng=np.random.default_rng(0),
                                  budget=BUDGET, collides=collides)
    assert outcome.failure is Failure.COLLISION
    assert "cupboard" in outcome.detail and "RARM_LINK3" in outcome.detail
    assert seen  # every posture found was offered to the check, and rejected
    assert all(np.linalg.norm(robot.hand_poses(q)["right"].translation - targets[0].position)
               < 0.005 for q in seen)


# --- inputs --------------------------------------------------------------------------------

def test_grasp_targets_follow_the_object_pose():
    grasp = GraspSpec("backrest", (HandTarget("right", (-0.22, -0.15, 0.88), (1.0, 0.0, 0.0)),
                                   HandTarget("left", (-0.22, 0.15, 0.88), (1.0, 0.0, 0.0))))
    right, left = grasp_targets(grasp, Pose2D(1.0, 2.0, math.pi / 2), z=0.1)
    assert right.hand == "right" and left.hand == "left"
    assert right.position == pytest.approx((1.15, 1.78, 0.98))
    assert left.position == pytest.approx((0.85, 1.78, 0.98))
    assert right.approach == pytest.approx((0.0, 1.0, 0.0), abs=1e-12)


def test_hand_world_target_is_validated():
    target = HandWorldTarget("left", (1, 2, 3), (0.0, 0.0, 2.0))
    assert target.approach == (0.0, 0.0, 1.0) and target.position == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match="hand"):
        HandWorldTarget("middle", (0, 0, 0))
    with pytest.raises(ValueError, match="approach"):
        HandWorldTarget("right", (0, 0, 0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="more than one"):
        hand_tasks(None, [HandWorldTarget("right", (0, 0, 0)), HandWorldTarget("right", (1, 0, 0))])


def test_hand_approach_axis_is_read_from_the_description(robot, tmp_path):
    assert robot.description.hands["right"].approach == (1.0, 0.0, 0.0)
    text = (GEOMETRY / "robots" / "hrp2.yaml").read_text(encoding="utf-8")
    text = text.replace("approach: [1.0, 0.0, 0.0]}", "}")  # optional: defaults to +x
    (tmp_path / "robots").mkdir()
    path = tmp_path / "robots" / "bare.yaml"
    path.write_text(text.replace("urdf: hrp2.urdf", f"urdf: {GEOMETRY / 'robots' / 'hrp2.urdf'}"),
                    encoding="utf-8")
    bare = load_robot_description(path, allowed_roots=[GEOMETRY, tmp_path])
    assert bare.hands["left"].approach == (1.0, 0.0, 0.0)
