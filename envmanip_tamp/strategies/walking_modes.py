"""The walking modes (``--walking``), without importing the walking library.

``pattern``: every walk of a plan gets footsteps, a walking pattern (ZMP, CoM) and a
whole-body walking motion (`envmanip_tamp.strategies.walking_patterns`); ``none``: base paths
only. The command line builds its choices from here, so that ``envmanip --help`` stays fast.
"""

from __future__ import annotations

__all__ = ["NONE", "PATTERN", "WALKING_MODES"]

PATTERN = "pattern"
NONE = "none"
WALKING_MODES: tuple[str, ...] = (PATTERN, NONE)
"""Every walking mode. ``none`` is the default (``pattern`` for ``--cost time``): the
whole-body walking motions are not yet found for every holding posture (README, Walking)."""
