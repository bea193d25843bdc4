"""Plans: the model (`model`), the plan file format (`io`) and figures (`render`).

`render` is not imported here: it pulls in matplotlib, which plan readers and
writers do not need.
"""

from envmanip_tamp.plan.io import plan_from_json, plan_to_json, read_plan, write_plan
from envmanip_tamp.plan.model import (
    PLAN_FORMAT,
    STATUSES,
    STEP_TYPES,
    DisplaceStep,
    GraspStep,
    Metrics,
    Plan,
    ReleaseStep,
    Step,
    WalkStep,
)

__all__ = [
    "PLAN_FORMAT",
    "STATUSES",
    "STEP_TYPES",
    "DisplaceStep",
    "GraspStep",
    "Metrics",
    "Plan",
    "ReleaseStep",
    "Step",
    "WalkStep",
    "plan_from_json",
    "plan_to_json",
    "read_plan",
    "write_plan",
]
