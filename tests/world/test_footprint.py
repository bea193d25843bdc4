"""The pure-Python footprint overlap test is exact on cases with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from envmanip_tamp.world.footprint import Footprint, overlaps, separation
from envmanip_tamp.world.shapes import Pose2D, wrap_angle


def rect(x, y, yaw, length, width):
    return Footprint.rectangle(Pose2D(x, y, yaw), length, width)


def test_rectangles_gap_is_exact_for_parallel_faces():
    a = rect(0, 0, 0, 1.0, 1.0)
    b = rect(1.3, 0, 0, 1.0, 1.0)
    assert separation(a, b) == pytest.approx(0.3)
    assert not overlaps(a, b)


def test_rotated_square_overlap_found_by_separating_axes():
    a = rect(0, 0, 0, 1.0, 1.0)
    b = rect(1.15, 0, math.pi / 4, 1.0, 1.0)  # its corner pokes 0.057 m into a
    assert overlaps(a, b)
    c = rect(1.25, 0, math.pi / 4, 1.0, 1.0)
    assert not overlaps(a, c)


def test_disk_against_rectangle_corner():
    a = rect(0, 0, 0, 1.0, 1.0)
    # the disk centre lies diagonally off the corner (0.5, 0.5) at distance 0.1
    d = 0.1 / math.sqrt(2)
    assert not overlaps(a, Footprint.disk(0.5 + d + 0.05 / math.sqrt(2), 0.5 + d + 0.05 / math.sqrt(2), 0.1))
    assert overlaps(a, Footprint.disk(0.5 + d, 0.5 + d, 0.15))


def test_disks():
    assert separation(Footprint.disk(0, 0, 1), Footprint.disk(3, 0, 1)) == pytest.approx(1.0)
    assert overlaps(Footprint.disk(0, 0, 1), Footprint.disk(1.5, 0, 1))


def test_overlap_agrees_with_point_sampling_on_random_pairs():
    rng = np.random.default_rng(7)
    grid = np.stack(np.meshgrid(np.linspace(-2, 2, 161), np.linspace(-2, 2, 161)), -1).reshape(-1, 2)
    checked = 0
    for _ in range(60):
        a = rect(*rng.uniform(-0.5, 0.5, 2), rng.uniform(-3, 3), *rng.uniform(0.2, 1.2, 2))
        b = (rect(*rng.uniform(-1, 1, 2), rng.uniform(-3, 3), *rng.uniform(0.2, 1.2, 2))
             if rng.random() < 0.6 else Footprint.disk(*rng.uniform(-1, 1, 2), rng.uniform(0.1, 0.6)))
        sep = separation(a, b)
        if abs(sep) < 0.05:
            continue  # too close to call on a 2.5 cm grid
        both = bool(np.any(a.contains_points(grid) & b.contains_points(grid)))
        assert both == (sep < 0), (sep, both)
        checked += 1
    assert checked > 30


def test_wrap_angle_range():
    for a in np.linspace(-10, 10, 101):
        w = wrap_angle(a)
        assert -math.pi <= w < math.pi
        assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-9)
