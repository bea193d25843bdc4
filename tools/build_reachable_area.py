"""Build (and cache) the reachable area of a robot's hands ahead of planning.

Usage::

    python tools/build_reachable_area.py                    # the built-in hrp2
    python tools/build_reachable_area.py path/to/robot.yaml --step 0.05
    python tools/build_reachable_area.py --force --workers 1 --cache-dir /tmp/cache

The map lands where the planner looks for it (``$ENVMANIP_CACHE``, else
``$XDG_CACHE_HOME/envmanip-tamp``, else ``~/.cache/envmanip-tamp``, unless ``--cache-dir``),
keyed by a hash of the robot description, its URDF and the grid: the planner then loads it
in milliseconds instead of building it on first use. Prints progress to stderr and a summary
to stdout.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.errors import InputError
from envmanip_tamp.resources import shipped_geometry
from envmanip_tamp.samplers.reachable_area import (
    GridSpec,
    build_reachable_area,
    cache_key,
    cache_path,
    load_reachable_area,
    save_reachable_area,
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
    args = parser.parse_args(argv)

    path = builtin_robot_path(args.robot, [shipped_geometry()]) or Path(args.robot)
    try:
        description = load_robot_description(path, allowed_roots=[path.resolve().parent.parent])
    except InputError as exc:
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        return 2
    grid = GridSpec(step=args.step)
    target = cache_path(description, grid, args.cache_dir)
    if not args.force and load_reachable_area(target, cache_key(description, grid)) is not None:
        print(f"{description.name}: already cached at {target}")
        return 0
    robot = PinocchioRobot(description)
    start = time.perf_counter()
    area = build_reachable_area(robot, grid=grid, progress=_progress_bar(),
                                workers=args.workers)
    seconds = time.perf_counter() - start
    save_reachable_area(area, target)
    cells = int(area.maps["right"].size)
    counts = ", ".join(f"{hand} {area.count(hand)}" for hand in area.maps)
    print(f"{description.name}: {cells} cells per hand (grid {grid.shape}, step {grid.step} m), "
          f"reachable: {counts}; built in {seconds:.1f} s; written to {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
