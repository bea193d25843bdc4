"""Where a sweep's runs execute: each in a fresh process, here or on a Dask cluster.

Every run is isolated the same way, whatever the executor: `run_isolated` starts
``python -m envmanip_tamp.bench.worker`` for it (its own world, its own OMPL seed), waits
for it at most the run's time limit plus `KILL_MARGIN_S`, kills it past that (a
``timeout`` row) and turns a process that died without a result into an ``error`` row.
Executors differ only in where `run_isolated` is called:

* `LocalExecutor`: up to ``jobs`` at once from threads of this process (the threads only
  wait; the work is in the run processes).
* `DaskExecutor`: as tasks of a Dask distributed cluster (``dask[distributed]``, an optional
  extra), given its scheduler's address or started here as a local cluster. Each worker
  starts its run processes, so the package and the input files must be installed and at
  the same paths on the workers.

Both yield each run's `RunOutcome` as soon as it ends. If the consumer stops early (an
interrupt), the runs still going are killed and those not started are dropped.
"""

from __future__ import annotations

import importlib.util
import json
import logging
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

from envmanip_tamp.bench.runs import RunOutcome, RunSpec, error_message, spec_row

log = logging.getLogger(__name__)

DEFAULT_TARGET = "envmanip_tamp.bench.runs:execute_run"
"""The function a run process calls: the real planner."""
KILL_MARGIN_S = 30.0
"""A run's process is killed this long (s) after its time limit: room for the process to
start (about 1.5 s), to build the world and to validate the plan past the planner's deadline."""
STDERR_TAIL = 4000
"""How much of a dead run's stderr (characters) is kept to say why it died."""
EXECUTORS = ("local", "dask")


class Executor(Protocol):
    """Runs specs, yielding each outcome as its run ends (in any order)."""

    def results(self, specs: Sequence[RunSpec]) -> Iterator[RunOutcome]: ...


@dataclass(frozen=True, slots=True)
class Isolation:
    """How a run process is run.

    Attributes:
        target: the ``module:function`` it calls with the `RunSpec`.
        kill_margin_s: seconds past the run's time limit before it is killed.
    """

    target: str = DEFAULT_TARGET
    kill_margin_s: float = KILL_MARGIN_S

    def kill_after_s(self, spec: RunSpec) -> float:
        return spec.time_limit_s + self.kill_margin_s


class ProcessRegistry:
    """The live run processes of an executor, so that closing it can kill them."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._live: set[subprocess.Popen] = set()
        self._closed = False

    def started(self, proc: subprocess.Popen) -> None:
        with self._lock:
            if self._closed:
                proc.kill()
            self._live.add(proc)

    def ended(self, proc: subprocess.Popen) -> None:
        with self._lock:
            self._live.discard(proc)

    def kill_all(self) -> None:
        """Kill every live run process; any started from now on is killed at once."""
        with self._lock:
            self._closed = True
            for proc in self._live:
                if proc.poll() is None:
                    proc.kill()


def run_isolated(
    spec: RunSpec, isolation: Isolation = Isolation(), registry: ProcessRegistry | None = None
) -> RunOutcome:
    """Run ``spec`` in a fresh process; never raises for anything the run does.

    Returns the run's outcome, with ``run_time_s`` the wall-clock time from starting the
    process to its end; a ``timeout`` row if it was killed at ``isolation.kill_after_s``;
    an ``error`` row if it died without a result.
    """
    started = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="envmanip-run-") as folder:
            return _run_in(Path(folder), spec, isolation, registry, started)
    except Exception as exc:  # noqa: BLE001 - cannot start a process, no temporary folder, ...
        elapsed = time.perf_counter() - started
        return RunOutcome(
            spec_row(
                spec,
                "error",
                f"could not run: {error_message(exc)}",
                planning_time_s=elapsed,
                run_time_s=elapsed,
            )
        )


def _run_in(
    folder: Path, spec: RunSpec, isolation: Isolation, registry: ProcessRegistry | None, started: float
) -> RunOutcome:
    request, result, stderr_path = folder / "request.json", folder / "result.json", folder / "stderr.txt"
    request.write_text(
        json.dumps({"target": isolation.target, "spec": spec.to_dict(), "parent": os.getpid()}),
        encoding="utf-8",
    )
    limit = isolation.kill_after_s(spec)
    with open(stderr_path, "wb") as stderr:
        # a session of its own: a Ctrl-C at the terminal reaches the sweep, which kills the run
        proc = subprocess.Popen(
            [sys.executable, "-m", "envmanip_tamp.bench.worker", str(request), str(result)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=stderr,
            start_new_session=True,
        )
        if registry is not None:
            registry.started(proc)
        try:
            code = proc.wait(timeout=limit)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            elapsed = time.perf_counter() - started
            reason = (
                f"killed at the hard limit of {limit:g} s (time limit {spec.time_limit_s:g} s "
                f"+ {isolation.kill_margin_s:g} s)"
            )
            return RunOutcome(spec_row(spec, "timeout", reason, planning_time_s=elapsed, run_time_s=elapsed))
        finally:
            if registry is not None:
                registry.ended(proc)
    elapsed = time.perf_counter() - started
    if code == 0 and result.is_file():
        try:
            outcome = RunOutcome.from_json(result.read_text(encoding="utf-8"))
        except (ValueError, KeyError, TypeError) as exc:
            why = f"unreadable result: {error_message(exc)}"
        else:
            return RunOutcome(replace(outcome.row, run_time_s=elapsed), outcome.plan_json)
    else:
        why = _death(code, stderr_path)
    return RunOutcome(spec_row(spec, "error", why, planning_time_s=elapsed, run_time_s=elapsed))


def _death(code: int, stderr_path: Path) -> str:
    """Why a run process ended without a result: its exit status or signal and the last
    line it wrote on stderr."""
    if code < 0:
        try:
            how = f"killed by {signal.Signals(-code).name}"
        except ValueError:
            how = f"killed by signal {-code}"
    else:
        how = f"exited with status {code}"
    try:
        size = stderr_path.stat().st_size
        with open(stderr_path, "rb") as handle:
            handle.seek(max(0, size - STDERR_TAIL))
            tail = handle.read().decode("utf-8", "replace")
    except OSError:
        tail = ""
    lines = [line.strip() for line in tail.splitlines() if line.strip()]
    return f"run process {how}" + (f": {lines[-1]}" if lines else "")


class LocalExecutor:
    """Runs on this machine, ``jobs`` at a time, each in a fresh process."""

    def __init__(self, jobs: int = 1, isolation: Isolation = Isolation()) -> None:
        if jobs < 1:
            raise ValueError(f"jobs: expected at least 1, got {jobs}")
        self.jobs = jobs
        self.isolation = isolation

    def results(self, specs: Sequence[RunSpec]) -> Iterator[RunOutcome]:
        if not specs:
            return
        registry = ProcessRegistry()
        pool = ThreadPoolExecutor(max_workers=min(self.jobs, len(specs)), thread_name_prefix="envmanip-run")
        futures = [pool.submit(run_isolated, spec, self.isolation, registry) for spec in specs]
        try:
            for future in as_completed(futures):
                yield future.result()  # run_isolated returns a row for whatever the run does
        finally:
            registry.kill_all()
            pool.shutdown(wait=True, cancel_futures=True)


@contextmanager
def _distributed_logs_follow_ours() -> Iterator[None]:
    """While a sweep runs on Dask, its ``distributed`` loggers (which set themselves to INFO)
    log no more than the application asked for: what the root logger lets through."""
    logger = logging.getLogger("distributed")
    before = logger.level
    logger.setLevel(max(logging.getLogger().getEffectiveLevel(), before))
    try:
        yield
    finally:
        logger.setLevel(before)


def dask_available() -> bool:
    """Whether ``dask.distributed`` can be imported (the ``dask`` extra)."""
    return importlib.util.find_spec("distributed") is not None


class DaskExecutor:
    """Runs as tasks of a Dask distributed cluster, each in a fresh process on its worker.

    Args:
        scheduler: the scheduler's address (``tcp://host:8786``); None starts a local
            cluster of ``workers`` processes for the sweep (and stops it after).
        workers: workers of the local cluster (one run at a time each).
        isolation: how each run process is run.
        warm_up: ``(domain, scene files)``: before the runs, every worker loads or builds
            the reachable area of these scenes' robots (see `envmanip_tamp.bench.runs.warm_up`).
    """

    def __init__(
        self,
        scheduler: str | None = None,
        *,
        workers: int = 1,
        isolation: Isolation = Isolation(),
        warm_up: tuple[str, tuple[str, ...]] | None = None,
    ) -> None:
        self.scheduler = scheduler
        self.workers = workers
        self.isolation = isolation
        self.warm_up = warm_up

    def results(self, specs: Sequence[RunSpec]) -> Iterator[RunOutcome]:
        if not specs:
            return
        import distributed  # noqa: F401 - first: importing it sets its loggers' levels

        with _distributed_logs_follow_ours():
            yield from self._results(specs)

    def _results(self, specs: Sequence[RunSpec]) -> Iterator[RunOutcome]:
        from distributed import Client, LocalCluster
        from distributed import as_completed as dask_completed

        cluster = None
        if self.scheduler is None:
            cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
        client = Client(cluster if cluster is not None else self.scheduler)
        futures = []
        try:
            if self.warm_up is not None:
                self._warm_up(client)
            futures = [client.submit(run_isolated, spec, self.isolation, pure=False) for spec in specs]
            spec_of = {future.key: spec for future, spec in zip(futures, specs)}
            for future in dask_completed(futures):
                try:
                    yield future.result()
                except Exception as exc:  # noqa: BLE001 - the worker itself died (run_isolated never raises)
                    spec = spec_of[future.key]
                    yield RunOutcome(spec_row(spec, "error", f"dask task failed: {error_message(exc)}"))
        finally:
            if futures:
                client.cancel(futures)
            client.close()
            if cluster is not None:
                cluster.close()

    def _warm_up(self, client) -> None:
        from envmanip_tamp.bench.runs import warm_up

        domain, scene_files = self.warm_up
        try:
            client.run(warm_up, domain, list(scene_files))
        except Exception as exc:  # noqa: BLE001 - the runs will say what is wrong, each in its row
            log.warning("preparing the Dask workers failed: %s", error_message(exc))
