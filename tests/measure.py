"""Peak memory of a command-line run in a process of its own, for the memory tests and the
scale benchmarks.

`DRIVER` runs ``envmanip`` in the process it starts in and prints that process's peak
resident memory on the last line of stderr: ``VmHWM`` (Linux), the peak of this process image
alone. ``resource``'s ``ru_maxrss`` would not do: a child forked from the test runner keeps
the runner's peak across ``exec`` (a 0.7 GB pytest process makes every child report 0.7 GB).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence

DRIVER = """
import resource, sys
from envmanip_tamp.cli import main

def peak_kb():
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss

try:
    status = main(sys.argv[1:])
finally:
    print(f"peak_rss_kb={peak_kb()}", file=sys.stderr)
sys.exit(status)
"""
"""``python -c DRIVER ARGS...``: ``envmanip ARGS...``, then ``peak_rss_kb=N`` on stderr."""

GIB = 2**30


def run_measured(args: Sequence[str], *, timeout: float | None = None,
                 own_cache: bool = True) -> tuple[int, float, str]:
    """Exit status, peak resident memory (GiB) and stderr of ``envmanip ARGS`` in a process of
    its own; with ``own_cache``, with a cache folder of its own (what other tests left in the
    session's cache, such as a truncated map, is not this run's to load)."""
    with tempfile.TemporaryDirectory(prefix="envmanip-memory-") as cache:
        env = {**os.environ, "ENVMANIP_CACHE": cache} if own_cache else None
        done = subprocess.run([sys.executable, "-c", DRIVER, *args], capture_output=True, text=True,
                              timeout=timeout, check=False, env=env)
    rss_kb = int(done.stderr.strip().splitlines()[-1].split("=", 1)[1])
    return done.returncode, rss_kb * 1024 / GIB, done.stderr
