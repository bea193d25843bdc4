"""Backends: the only modules that import pybullet, pinocchio, clarabel, ompl and fcl.

Names the collision backends give to what is not a scene object; the angle brackets keep
them apart from scene names (``[A-Za-z][A-Za-z0-9_-]*``).
"""

FLOOR = "<floor>"
"""The floor plane (z = 0) in collision answers."""

BOUNDS = "<bounds>"
"""The walls just outside ``scene.bounds`` that keep footprints on the walkable floor."""

ROBOT = "<robot>"
"""The robot in PyBullet contacts (its links are named by their URDF link names)."""
