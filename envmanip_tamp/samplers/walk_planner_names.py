"""The names of the walking planners (``--walk-planner``), without importing any of them.

The command line builds its choices from here, so that ``envmanip --help`` and
``envmanip check`` do not load OMPL or the lattice search. `SE2_PLANNER_NAMES` spells out
the keys of `envmanip_tamp.backends.ompl_planning.SE2_PLANNERS` (a test checks that the two
agree); `envmanip_tamp.samplers.walking_path.sample_walking_path` is what plans with them.
"""

from __future__ import annotations

__all__ = ["LATTICE", "SE2_PLANNER_NAMES", "WALK_PLANNERS", "walk_planners"]

LATTICE = "lattice"
"""The walking planner on the configuration lattice (`envmanip_tamp.samplers.walking_lattice`)."""

SE2_PLANNER_NAMES: tuple[str, ...] = ("aorrtc", "bitstar", "informedrrtstar", "rrt", "rrtconnect", "rrtstar")
"""OMPL's SE(2) planners, sorted: the keys of `envmanip_tamp.backends.ompl_planning.SE2_PLANNERS`."""

WALK_PLANNERS: tuple[str, ...] = (LATTICE, *SE2_PLANNER_NAMES)
"""Every walking planner, the lattice first."""


def walk_planners() -> tuple[str, ...]:
    """The walking planners `sample_walking_path` knows: the lattice, then OMPL's SE(2) planners."""
    return WALK_PLANNERS
