"""Humanoid walking: footsteps along a base path and a balanced walking pattern (issue 11).

- :mod:`~envmanip_tamp.walking.steps`: footsteps, stance feet, the step-limit test;
- :mod:`~envmanip_tamp.walking.footsteps`: the path-following footstep planner with repair;
- :mod:`~envmanip_tamp.walking.footstep_check`: the validator's footstep checks;
- :mod:`~envmanip_tamp.walking.zmp`: support phases, ZMP reference, support-polygon margin;
- :mod:`~envmanip_tamp.walking.preview`: preview control of the cart-table model (Kajita 2003);
- :mod:`~envmanip_tamp.walking.pattern`: the pattern of one walk, as the plan file stores it;
- :mod:`~envmanip_tamp.walking.motion`: the whole-body walking motion (IK on soles and CoM);
- :mod:`~envmanip_tamp.walking.physics`: its replay in PyBullet's physics (is it balanced?).

Footsteps, ZMP and preview control are pure numpy/scipy over :mod:`envmanip_tamp.world` values
(collision tests come in as callables); the motion and its replay use the backends.
"""

from envmanip_tamp.walking.footstep_check import check_footsteps
from envmanip_tamp.walking.footsteps import FootstepFailure, FootstepPlan, plan_footsteps
from envmanip_tamp.walking.motion import MotionFailure, WalkingMotion, walking_motion
from envmanip_tamp.walking.pattern import HeldMass, WalkingPattern, walking_pattern
from envmanip_tamp.walking.steps import Feet, Footstep, stance_feet

__all__ = [
    "Feet",
    "Footstep",
    "FootstepFailure",
    "FootstepPlan",
    "HeldMass",
    "MotionFailure",
    "WalkingMotion",
    "WalkingPattern",
    "check_footsteps",
    "plan_footsteps",
    "stance_feet",
    "walking_motion",
    "walking_pattern",
]
