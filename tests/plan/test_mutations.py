"""The mutation corpus (issue 13): real solved plans of the catalogue, each corrupted in one way,
must be rejected, as a `Violation` and never an exception, by the check that names the fault.

Plans: ``paper_lab`` (0 walk, 1 grasp brown_box_5, 2 displace, 3 release, 4 walk, 5 grasp
red_chair_2, 6 displace, 7 release, 8 walk, ...) and ``doorway_chair`` (0 walk, 1 grasp
red_chair_1, 2 displace, 3 release, 4 walk), solved once per module by the task-graph strategy.
A mutation returns the corrupted plan and the scene it is checked in (the scene itself when
the plan alone is corrupted; a scene with a desk added where a desk is the point).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.plan.model import Plan, displaced_objects
from envmanip_tamp.planner import solve
from envmanip_tamp.validation import Violation, validate_plan
from envmanip_tamp.world.scene import Scene
from envmanip_tamp.world.se2 import CHECK_STEP, compose, densify, relative
from envmanip_tamp.world.shapes import Box, FixedObject, Pose2D

ROOT = Path(__file__).resolve().parents[2]
SCENES = ("paper_lab", "doorway_chair")


class Case:
    """A solved catalogue scene: its scene, plan and robot model."""

    def __init__(self, name: str):
        inputs = load_inputs(ROOT / "domains" / "envmanip.pddl", ROOT / "scenes" / f"{name}.yaml")
        self.scene: Scene = inputs.scene
        self.plan: Plan = solve(inputs, strategy="task-graph", cost="distance", seed=0, time_limit_s=60.0)
        assert self.plan.status == "solved", self.plan.reason
        self.robot = PinocchioRobot(self.scene.robot)


class Cases(dict):
    """The solved scenes, each solved on first use (the default suite solves ``paper_lab`` only)."""

    def __missing__(self, name: str) -> Case:
        self[name] = case = Case(name)
        return case


@pytest.fixture(scope="module")
def cases() -> Cases:
    return Cases()


# --- editing helpers ---------------------------------------------------------------------------

def step(plan: Plan, index: int, **changes) -> Plan:
    """The plan with step ``index`` changed."""
    steps = list(plan.steps)
    steps[index] = replace(steps[index], **changes)
    return replace(plan, steps=tuple(steps))


def forced_step(plan: Plan, index: int, **changes) -> Plan:
    """`step`, past the plan model's checks (see `forced`)."""
    steps = list(plan.steps)
    steps[index] = replace(steps[index], **changes)
    return forced(plan, steps=tuple(steps))


def steps_without(plan: Plan, *indices: int) -> Plan:
    """The plan without the steps ``indices`` (its displaced list kept consistent)."""
    steps = tuple(s for k, s in enumerate(plan.steps) if k not in indices)
    return replace(plan, steps=steps, displaced=tuple(displaced_objects(steps)))


def forced(plan: Plan, **fields) -> Plan:
    """A copy with ``fields`` set past the plan model's own checks (as a hand-edited file
    the model would refuse; the validator must still name the fault)."""
    out = replace(plan)
    for name, value in fields.items():
        object.__setattr__(out, name, value)
    return out


def rows(plan: Plan, index: int) -> np.ndarray:
    """Step ``index``'s trajectory as a new array (vectors x joints)."""
    return np.array(plan.steps[index].trajectory, dtype=float)


def joint(case: Case, name: str) -> int:
    return case.robot.joint_names.index(name)


def with_desk(scene: Scene, at, size=(0.3, 0.3, 0.72)) -> Scene:
    """The scene with a fixed desk (a box on the floor, 0.72 m high) centred at ``at``."""
    desk = FixedObject("desk_added", Box(size), Pose2D(float(at[0]), float(at[1]), float(at[2])))
    return replace(scene, fixed=(*scene.fixed, desk))


def shifted_trajectory(case: Case, plan: Plan, index: int, name: str, by: float) -> Plan:
    """Step ``index`` with joint ``name`` moved by ``by`` (rad) in every vector."""
    r = rows(plan, index)
    r[:, joint(case, name)] += by
    return step(plan, index, trajectory=r)


# --- the mutations: (case, plan, scene) -> (plan, scene) ---------------------------------------

Mutation = Callable[[Case, Plan, Scene], tuple[Plan, Scene]]


def walk_through_a_wall(case, plan, scene):
    walk = plan.steps[0]
    return step(plan, 0, path=[walk.path[0], (walk.path[0][0], 0.0, 0.0), walk.path[-1]]), scene


def walk_through_a_standing_object(case, plan, scene):
    walk, other = plan.steps[0], next(m for m in scene.movable if m.name not in plan.displaced)
    return step(plan, 0, path=[walk.path[0], other.pose.as_tuple(), walk.path[-1]]), scene


def walk_through_a_desk(case, plan, scene):
    walk = plan.steps[0]
    middle = np.mean(np.array(walk.path[:2]), axis=0)
    return step(plan, 0, path=[walk.path[0], tuple(middle), *walk.path[1:]]), with_desk(scene, middle)


def walk_through_a_displaced_object(case, plan, scene):
    walk, moved = plan.steps[4], plan.steps[2].to_pose
    return step(plan, 4, path=[walk.path[0], moved, walk.path[-1]]), scene


def wrong_start(case, plan, scene):
    path = [(x, y + 0.1, t) for x, y, t in plan.steps[0].path]
    return step(plan, 0, path=path), scene


def gap_between_walks(case, plan, scene):
    walk = plan.steps[4]
    return step(plan, 4, path=[(walk.path[0][0] + 0.05, *walk.path[0][1:]), *walk.path[1:]]), scene


def grasp_from_elsewhere(case, plan, scene):
    g = plan.steps[1]
    return step(plan, 1, stance=(g.stance[0] - 0.2, g.stance[1], g.stance[2])), scene


def teleported_object(case, plan, scene):
    d = plan.steps[2]
    start = (d.from_pose[0], d.from_pose[1] + 0.3, d.from_pose[2])
    return step(plan, 2, from_pose=start, object_path=[start, *d.object_path[1:]]), scene


def displaced_from_its_old_place(case, plan, scene):
    """The second displacement claims its object stands where the first one took another."""
    d = plan.steps[6]
    start = plan.steps[2].from_pose
    return step(plan, 6, from_pose=start, object_path=[start, *d.object_path[1:]]), scene


def displace_ends_elsewhere_than_to(case, plan, scene):
    d = plan.steps[2]
    to = (d.to_pose[0] + 0.3, d.to_pose[1], d.to_pose[2])
    return step(plan, 2, to_pose=to), scene


def object_path_leaves_from_elsewhere(case, plan, scene):
    d = plan.steps[2]
    return step(plan, 2, object_path=[(d.from_pose[0], d.from_pose[1] - 0.2, d.from_pose[2]),
                                      *d.object_path[1:]]), scene


def object_slips_in_the_hands(case, plan, scene):
    d = plan.steps[2]
    end = (d.to_pose[0] + 0.1, d.to_pose[1] + 0.1, d.to_pose[2])
    return step(plan, 2, to_pose=end, object_path=[*d.object_path[:-1], end]), scene


def object_path_shorter_than_base_path(case, plan, scene):
    d = plan.steps[2]
    return step(plan, 2, object_path=[d.object_path[0], d.object_path[-1]]), scene


def displaced_beyond_its_range(case, plan, scene):
    d = plan.steps[2]
    obj = scene.movable_named(d.object)
    short = replace(obj, range=0.05)
    return plan, replace(scene, movable=tuple(short if m is obj else m for m in scene.movable))


def inside(pose, point, half_length: float, half_width: float) -> bool:
    """Whether ``point`` (x, y) is inside the rectangle of half sizes centred at ``pose``."""
    ahead, aside, _ = relative(Pose2D(*pose), Pose2D(point[0], point[1], 0.0)).as_tuple()
    return abs(ahead) < half_length and abs(aside) < half_width


def swept_clear_of_the_robot(scene: Scene, d, margin: float = 0.05):
    """A point (x, y, 0) that the footprint of the object of displace step ``d`` sweeps over
    (``margin`` m inside it) but no footprint of the robot along its base path comes within
    ``margin`` of, nor the object's footprint where it was grasped (where the arms reach)."""
    length, width = scene.robot.footprint
    robot = [(p, length / 2 + margin, width / 2 + margin) for p in densify(np.array(d.path), CHECK_STEP)]
    size = scene.movable_named(d.object).type.shape.size
    carried = densify(np.array(d.object_path), CHECK_STEP)
    xs, ys = np.array(d.object_path)[:, 0], np.array(d.object_path)[:, 1]
    for x in np.arange(xs.min() - 0.3, xs.max() + 0.3, 0.02):
        for y in np.arange(ys.min() - 0.3, ys.max() + 0.3, 0.02):
            if inside(d.from_pose, (x, y), size[0] / 2 + 0.25, size[1] / 2 + 0.25):
                continue
            if any(inside(p, (x, y), a, b) for p, a, b in robot):
                continue
            if any(inside(w, (x, y), size[0] / 2 - margin, size[1] / 2 - margin) for w in carried):
                return (float(x), float(y), 0.0)
    raise AssertionError("the object sweeps nowhere the robot does not")


def last_displace(plan: Plan) -> int:
    return max(k for k, st in enumerate(plan.steps) if st.action == "displace")


def carried_into_a_desk(case, plan, scene):
    """A desk leg stands where the last carried object sweeps, clear of the robot's footprints."""
    d = plan.steps[last_displace(plan)]
    return plan, with_desk(scene, swept_clear_of_the_robot(scene, d), size=(0.06, 0.06, 0.72))


def carried_chair_into_a_desk(case, plan, scene):
    return plan, with_desk(scene, swept_clear_of_the_robot(scene, plan.steps[6]), size=(0.06, 0.06, 0.72))


def carried_object_pulled_into_the_body(case, plan, scene):
    """The shoulders pitch back while carrying (0.1 rad a vector, balanced, clear of the
    scene): the object in the hands comes back into the robot's legs, though its footprint
    path is unchanged."""
    d = 2
    out = [np.array(plan.steps[1].trajectory[-1])]
    for _ in range(4):
        q = out[-1].copy()
        for side in "RL":
            q[joint(case, f"{side}ARM_JOINT0")] += 0.1
        out.append(q)
    return step(plan, d, trajectory=out), scene


def walk_off_the_floor(case, plan, scene):
    walk = plan.steps[0]
    far = (scene.bounds[0][0] - 1.0, walk.path[0][1], 0.0)
    return step(plan, 0, path=[walk.path[0], far, walk.path[-1]]), scene


def beyond_a_joint_limit(case, plan, scene):
    r = rows(plan, 3)
    k = joint(case, "RARM_JOINT0")
    r[-1, k] = case.robot.joint_limits()[1][k] + 0.01
    return step(plan, 3, trajectory=r), scene


def below_a_joint_limit_while_reaching(case, plan, scene):
    r = rows(plan, 1)
    k = joint(case, "LARM_JOINT3")
    r[len(r) // 2, k] = case.robot.joint_limits()[0][k] - 0.05
    return step(plan, 1, trajectory=r), scene


def com_outside_support(case, plan, scene):
    r = rows(plan, 3)
    for name in ("RLEG_JOINT4", "LLEG_JOINT4"):
        r[-1, joint(case, name)] += 0.3
    return step(plan, 3, trajectory=r), scene


def com_outside_support_while_reaching(case, plan, scene):
    r = rows(plan, 1)
    for name in ("RLEG_JOINT4", "LLEG_JOINT4"):
        r[len(r) // 2, joint(case, name)] -= 0.3
    return step(plan, 1, trajectory=r), scene


def left_foot_lifted(case, plan, scene):
    r = rows(plan, 3)
    r[-1, joint(case, "LLEG_JOINT3")] = 1.1
    return step(plan, 3, trajectory=r), scene


def arms_crossed(case, plan, scene):
    r = rows(plan, 3)
    for side, sign in (("R", 1.0), ("L", -1.0)):
        for k, value in ((0, -1.57), (1, 0.17 * sign), (2, 1.5 * sign), (3, -1.5)):
            r[-1, joint(case, f"{side}ARM_JOINT{k}")] = value
    return step(plan, 3, trajectory=r), scene


def arm_through_a_post(case, plan, scene):
    """A thin post between the robot and the object it reaches for: clear of the footprints,
    not of the arms."""
    g = plan.steps[1]
    post = compose(Pose2D(*g.stance), Pose2D(scene.robot.footprint[0] / 2.0 + 0.004, 0.0, 0.0))
    return plan, with_desk(scene, post.as_tuple(), size=(0.004, 0.8, 1.5))


def empty_release(case, plan, scene):
    return step(plan, 3, trajectory=[]), scene


def short_joint_vector(case, plan, scene):
    return forced_step(plan, 3, trajectory=rows(plan, 3)[:, :-1]), scene


def short_joint_vector_while_carrying(case, plan, scene):
    return forced_step(plan, 2, trajectory=rows(plan, 2)[:, :-1]), scene


def hand_away_from_the_object(case, plan, scene):
    return step(plan, 1, trajectory=plan.steps[1].trajectory[:1]), scene


def grasp_names_another_object(case, plan, scene):
    """The grasp names an object far away: the hands close on one the collision check no
    longer leaves out."""
    other = next(m for m in scene.movable if m.name not in plan.displaced)
    return step(plan, 1, object=other.name), scene


def grasp_of_an_unknown_object(case, plan, scene):
    return step(plan, 1, object="ghost"), scene


def skipped_release(case, plan, scene):
    return steps_without(plan, 3), scene


def release_without_grasp(case, plan, scene):
    return steps_without(plan, 1, 2), scene


def displace_without_grasp(case, plan, scene):
    return steps_without(plan, 1), scene


def displace_of_another_object(case, plan, scene):
    other = next(m for m in scene.movable if m.name not in plan.displaced)
    return forced_step(plan, 2, object=other.name), scene


def joint_jump_inside_a_reach(case, plan, scene):
    r = rows(plan, 1)
    r[len(r) // 2, joint(case, "HEAD_JOINT0")] += 0.3
    return step(plan, 1, trajectory=r), scene


def joint_jump_inside_a_release(case, plan, scene):
    r = rows(plan, 3)
    r[len(r) // 2:, joint(case, "HEAD_JOINT0")] += 0.2
    return step(plan, 3, trajectory=r), scene


def jump_between_grasp_and_displace(case, plan, scene):
    return shifted_trajectory(case, plan, 2, "HEAD_JOINT0", 0.05), scene


def jump_between_displace_and_release(case, plan, scene):
    return shifted_trajectory(case, plan, 3, "HEAD_JOINT0", 0.05), scene


def jump_across_a_walk(case, plan, scene):
    return shifted_trajectory(case, plan, 5, "HEAD_JOINT0", 0.05), scene


def goal_missed(case, plan, scene):
    last = len(plan.steps) - 1
    walk = plan.steps[last]
    return step(plan, last, path=[*walk.path[:-1], (walk.path[-1][0] - 0.3, *walk.path[-1][1:])]), scene


def displaced_list_missing_one(case, plan, scene):
    return forced(plan, displaced=plan.displaced[1:]), scene


def displaced_list_out_of_order(case, plan, scene):
    return forced(plan, displaced=tuple(reversed(plan.displaced))), scene


def joint_names_reordered(case, plan, scene):
    return replace(plan, joint_names=tuple(reversed(plan.joint_names))), scene


def status_timeout(case, plan, scene):
    return replace(plan, status="timeout", reason="time limit", steps=(), displaced=()), scene


def solved_without_steps(case, plan, scene):
    return forced(plan, steps=(), displaced=()), scene


def ends_holding(case, plan, scene):
    n = len(plan.steps)
    return steps_without(plan, n - 2, n - 1), scene


PAPER_LAB = [
    (walk_through_a_wall, 0, "base_collision"),
    (walk_off_the_floor, 0, "base_collision"),
    (walk_through_a_standing_object, 0, "base_collision"),
    (walk_through_a_desk, 0, "base_collision"),
    (walk_through_a_displaced_object, 4, "base_collision"),
    (wrong_start, 0, "start"),
    (gap_between_walks, 4, "continuity"),
    (grasp_from_elsewhere, 1, "continuity"),
    (teleported_object, 2, "from_pose"),
    (displaced_from_its_old_place, 6, "from_pose"),
    (displace_ends_elsewhere_than_to, 2, "object_path"),
    (object_path_leaves_from_elsewhere, 2, "object_path"),
    (object_slips_in_the_hands, 2, "held_rigid"),
    (object_path_shorter_than_base_path, 2, "held_rigid"),
    (displaced_beyond_its_range, 2, "range"),
    (carried_into_a_desk, 10, "carried_object_collision"),
    (carried_chair_into_a_desk, 6, "carried_object_collision"),
    (carried_object_pulled_into_the_body, 2, "carried_object_collision"),
    (beyond_a_joint_limit, 3, "joint_limit"),
    (below_a_joint_limit_while_reaching, 1, "joint_limit"),
    (com_outside_support, 3, "balance"),
    (com_outside_support_while_reaching, 1, "balance"),
    (left_foot_lifted, 3, "feet"),
    (arms_crossed, 3, "self_collision"),
    (arm_through_a_post, 1, "collision"),
    (empty_release, 3, "trajectory"),
    (short_joint_vector, 3, "trajectory"),
    (short_joint_vector_while_carrying, 2, "trajectory"),
    (hand_away_from_the_object, 1, "grasp_point"),
    (grasp_names_another_object, 1, "collision"),
    (grasp_of_an_unknown_object, 1, "holding"),
    (skipped_release, 3, "holding"),
    (release_without_grasp, 1, "holding"),
    (displace_without_grasp, 1, "holding"),
    (displace_of_another_object, 2, "holding"),
    (ends_holding, 10, "holding"),
    (joint_jump_inside_a_reach, 1, "joint_continuity"),
    (joint_jump_inside_a_release, 3, "joint_continuity"),
    (jump_between_grasp_and_displace, 2, "joint_jump_between_steps"),
    (jump_between_displace_and_release, 3, "joint_jump_between_steps"),
    (jump_across_a_walk, 5, "joint_jump_between_steps"),
    (goal_missed, 12, "goal"),
    (displaced_list_missing_one, None, "displaced"),
    (displaced_list_out_of_order, None, "displaced"),
    (joint_names_reordered, None, "joint_names"),
    (status_timeout, None, "status"),
    (solved_without_steps, None, "status"),
]
"""paper_lab mutations: (mutation, step rejected, check)."""

DOORWAY_CHAIR = [
    (walk_through_a_wall, 0, "base_collision"),
    (teleported_object, 2, "from_pose"),
    (carried_into_a_desk, 2, "carried_object_collision"),
    (carried_object_pulled_into_the_body, 2, "carried_object_collision"),
    (arm_through_a_post, 1, "collision"),
    (hand_away_from_the_object, 1, "grasp_point"),
    (skipped_release, 3, "holding"),
    (jump_between_displace_and_release, 3, "joint_jump_between_steps"),
    (joint_jump_inside_a_release, 3, "joint_continuity"),
    (goal_missed, 4, "goal"),
]
"""doorway_chair mutations."""

CORPUS = [("paper_lab", *m) for m in PAPER_LAB] + [("doorway_chair", *m) for m in DOORWAY_CHAIR]
SLOW_SCENES = ("doorway_chair",)
"""Scenes whose mutations run in the slow step only (each scene costs a solve)."""


def _params(entries):
    return [pytest.param(*e, id=f"{e[0]}-{e[1].__name__}",
                         marks=pytest.mark.slow if e[0] in SLOW_SCENES else ()) for e in entries]


@pytest.mark.parametrize("scene_name", [pytest.param(s, marks=pytest.mark.slow if s in SLOW_SCENES else ())
                                        for s in SCENES])
def test_the_solved_plans_are_valid(cases, scene_name):
    case = cases[scene_name]
    assert validate_plan(case.plan, case.scene, robot=case.robot) is None


def test_the_corpus_is_large_enough():
    assert len(CORPUS) >= 40


@pytest.mark.parametrize(("scene_name", "mutate", "index", "check"), _params(CORPUS))
def test_each_mutation_is_rejected_by_its_check(cases, scene_name, mutate, index, check):
    case = cases[scene_name]
    plan, scene = mutate(case, case.plan, case.scene)
    found = validate_plan(plan, scene, robot=case.robot)
    assert isinstance(found, Violation), "the corrupted plan was accepted"
    assert (found.step, found.check) == (index, check), str(found)
    assert found.message
