"""Build (and cache) the reachable area of a robot's hands ahead of planning, or ship it.

Usage::

    python tools/build_reachable_area.py                    # the built-in hrp2
    python tools/build_reachable_area.py path/to/robot.yaml --step 0.05
    python tools/build_reachable_area.py --force --workers 1 --cache-dir /tmp/cache
    python tools/build_reachable_area.py --ship             # geometry/robots/hrp2.reachable.npz

The map lands where the planner looks for it (``$ENVMANIP_CACHE``, else
``$XDG_CACHE_HOME/envmanip-tamp``, else ``~/.cache/envmanip-tamp``, unless ``--cache-dir``),
keyed by a hash of the robot description, its URDF and the grid: the planner then loads it
in milliseconds instead of building it on first use. Prints progress to stderr and a summary
to stdout.

``--ship`` writes it beside the robot's description instead (``hrp2.yaml`` ->
``hrp2.reachable.npz``), where the planner finds it on a machine that never built it; the
file is only used while its key matches the robot's files. A maintainer who changes a
built-in robot (or the map's algorithm) runs ``--ship`` and commits the file: the same robot
gives the same bytes (a map already in the cache is reused unless ``--force``). The default
grid is the one the planner uses, so ``--ship`` takes no ``--step``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.errors import InputError
from envmanip_tamp.resources import shipped_geometry
from envmanip_tamp.samplers.reach_build import build_reachable_area, mirror_joints
from envmanip_tamp.samplers.reach_map import ReachGrid, cache_key
from envmanip_tamp.samplers.reachable_area import (
    cache_path,
    load_reachable_area,
    save_reachable_area,
    shipped_path,
)
from envmanip_tamp.world.robot import builtin_robot_path, load_robot_description


def _progress_bar(stream=sys.stderr):
    start = time.perf_counter()
    last = [-1]

    def report(done: int, total: int) -> None:
        percent = 100 * done // max(total, 1)
        if percent == last[0]:
            return
        last[0] = percent
        filled = percent * 40 // 100
        elapsed = time.perf_counter() - start
        stream.write(f"\r[{'#' * filled}{'.' * (40 - filled)}] {percent:3d}% "
                     f"{done}/{total} cells  {elapsed:5.1f} s")
        if done >= total:
            stream.write("\n")
        stream.flush()

    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("robot", nargs="?", default="hrp2",
                        help="a built-in robot name or a robot description file (default hrp2)")
    parser.add_argument("--step", type=float, default=0.05, help="grid step, m (default 0.05)")
    parser.add_argument("--cache-dir", type=Path, default=None, help="cache folder")
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes (default: one per hand on 2+ cores)")
    parser.add_argument("--force", action="store_true", help="rebuild even if cached")
    parser.add_argument("--ship", action="store_true",
                        help="write the map beside the robot description, where the planner finds "
                             "it without a cache (how the built-in robots ship theirs)")
    args = parser.parse_args(argv)
    if args.ship and args.step != ReachGrid().step:
        parser.error("--ship writes the map of the planner's grid: drop --step")

    path = builtin_robot_path(args.robot, [shipped_geometry()]) or Path(args.robot)
    try:
        description = load_robot_description(path, allowed_roots=[path.resolve().parent.parent])
    except InputError as exc:
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        return 2
    grid = ReachGrid(step=args.step)
    key = cache_key(description, grid)
    cached = cache_path(description, grid, args.cache_dir)
    target = shipped_path(description) if args.ship else cached
    if not args.force and load_reachable_area(target, key) is not None:
        print(f"{description.name}: already {'shipped' if args.ship else 'cached'} at {target}")
        return 0
    robot = PinocchioRobot(description)
    area = None if args.force or not args.ship else load_reachable_area(cached, key)
    if area is not None:
        summary = f"taken from the cache {cached}"
    else:
        start = time.perf_counter()
        area = build_reachable_area(robot, grid=grid, progress=_progress_bar(),
                                    workers=args.workers)
        summary = f"built in {time.perf_counter() - start:.1f} s"
    save_reachable_area(area, target, mirror=mirror_joints(robot))
    cells = int(area.maps["right"].size)
    counts = ", ".join(f"{hand} {area.count(hand)}" for hand in area.maps)
    print(f"{description.name}: {cells} cells per hand (grid {grid.shape}, step {grid.step} m), "
          f"reachable: {counts}; {summary}; written to {target} "
          f"({target.stat().st_size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
