"""envmanip-tamp: environment manipulation planning for humanoid robots.

Implements the planner of Okada et al., "Environment Manipulation Planner for Humanoid
Robots Using Task Graph That Generates Action Sequence" (IROS 2004) inside a PDDL-style
task-and-motion planner.
"""

__version__ = "0.1.0"
