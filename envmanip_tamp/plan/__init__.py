"""Plans: the model (`model`), the plan file, written (`writer`) and read back validated
(`reader`), and the walk bounds (`walk_bound`).

A plan's checks live in `envmanip_tamp.validation`, its figures in `envmanip_tamp.render`.
"""

from envmanip_tamp.plan.model import (
    PLAN_FORMAT,
    STATUSES,
    STEP_TYPES,
    DisplaceStep,
    GraspStep,
    Metrics,
    Plan,
    PlanStatus,
    PushStep,
    ReleaseStep,
    Step,
    WalkStep,
)
from envmanip_tamp.plan.reader import plan_from_json, read_plan
from envmanip_tamp.plan.writer import plan_to_json, write_plan

__all__ = [
    "PLAN_FORMAT",
    "STATUSES",
    "STEP_TYPES",
    "DisplaceStep",
    "GraspStep",
    "Metrics",
    "Plan",
    "PlanStatus",
    "PushStep",
    "ReleaseStep",
    "Step",
    "WalkStep",
    "plan_from_json",
    "plan_to_json",
    "read_plan",
    "write_plan",
]
