"""The ``envmanip`` command line: the only place that prints or exits.

Each subcommand is a function ``(args) -> exit status`` registered in `COMMANDS`.
Bad input (an `InputError`) prints one ``error: FILE[:LINE]: ...`` line per problem
on stderr and exits 2, with nothing written; ``--debug`` shows tracebacks instead.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from envmanip_tamp import __version__
from envmanip_tamp.atomic import check_writable
from envmanip_tamp.errors import EnvmanipError, InputError
from envmanip_tamp.resources import shipped_root

EXIT_OK = 0
EXIT_NO_PLAN = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

log = logging.getLogger("envmanip_tamp")


def _default_domain() -> Path:
    return shipped_root() / "domains" / "envmanip.pddl"


def _cmd_check(args: argparse.Namespace) -> int:
    from envmanip_tamp.inputs import load_inputs

    inputs = load_inputs(Path(args.domain), Path(args.scene))
    print(inputs.summary())
    return EXIT_OK


RENDER_VIEWS = ("top", "3d")


def _output(path: str | None, field: str, suffix: str) -> Path | None:
    """An output path, checked before any work so that bad input writes nothing."""
    if path is None:
        return None
    out = Path(path)
    if out.suffix.lower() != suffix:
        raise InputError.at(out, f"the output must be a {suffix} file", field=field, expected=f"a path ending in {suffix}")
    _check_writable_output(out, field)
    return out


def _check_writable_output(out: Path, field: str) -> None:
    """Refuse (`InputError`, before any work) an output path whose folder is missing or refuses
    new files, or that is a folder itself."""
    if not out.parent.is_dir():
        raise InputError.at(out, "output folder does not exist", field=field, expected="an existing folder")
    if out.is_dir():
        raise InputError.at(out, "is a folder", field=field, expected="a file path")
    try:
        check_writable(out.parent)
    except OSError as exc:
        raise InputError.at(out, f"cannot write in its folder: {exc.strerror or exc}", field=field,
                            expected="a folder where files can be created") from None


def _write_output(write: Callable[[], None], out: Path, field: str) -> None:
    """Run ``write`` (an atomic write of ``out``); a failure such as a full disk becomes an
    `InputError` (the atomic write has left no partial or temporary file)."""
    try:
        write()
    except OSError as exc:
        raise InputError.at(out, f"could not write the file: {exc.strerror or exc}", field=field,
                            expected="free space and a writable folder") from None


def _interrupted_plan(args: argparse.Namespace, inputs, started: float):
    """The plan file of a run stopped by Ctrl-C: status ``interrupted``, no steps."""
    from envmanip_tamp.plan.model import Metrics, Plan
    from envmanip_tamp.world.yamlio import NAME_PATTERN

    elapsed = time.perf_counter() - started
    if inputs is not None:
        scene, domain, phase = inputs.scene.name, inputs.domain.name, "while planning"
    else:
        stem = Path(args.scene).stem
        scene, domain = (stem if NAME_PATTERN.match(stem) else "unknown"), Path(args.domain).stem or "unknown"
        phase = "before planning began"
    return Plan(status="interrupted", reason=f"interrupted by the user (Ctrl-C) {phase}, after {elapsed:.2f} s",
                scene=scene, domain=domain, strategy=args.strategy, cost=args.cost, seed=args.seed,
                metrics=Metrics(planning_time_s=elapsed))


def _cmd_solve(args: argparse.Namespace) -> int:
    from envmanip_tamp.plan.writer import write_plan

    started = time.perf_counter()  # the time limit bounds the whole run, reading the inputs included
    plan_out = _output(args.output, "-o", ".json")
    if args.render is not None:
        from envmanip_tamp.render.formats import output_format  # no drawing library yet
    picture = _output(args.render, "--render", output_format(args.render) if args.render is not None else ".png")
    if not args.time_limit > 0:
        raise InputError.at("--time-limit", f"not a positive number of seconds: {args.time_limit}",
                            expected="a time limit > 0 s")
    memory_limit = _memory_limit(args.memory_limit)
    inputs = None
    try:
        if getattr(args, "interrupted_at_start", False):
            raise KeyboardInterrupt
        # the planner's libraries take a second or more to import: a Ctrl-C then still gets its plan file
        from envmanip_tamp.inputs import load_inputs
        from envmanip_tamp.planner import solve
        from envmanip_tamp.samplers.memory_budget import check_memory

        inputs = load_inputs(Path(args.domain), Path(args.scene))
        check_memory(inputs.scene, memory_limit)  # a floor too large: exit 2 before anything is built
        plan = solve(inputs, strategy=args.strategy, cost=args.cost, seed=args.seed,
                     time_limit_s=args.time_limit, progress=_progress_bar("reachable area"),
                     walk_planner=args.walk_planner, started=started, walking=args.walking,
                     memory_limit_gb=memory_limit)
    except KeyboardInterrupt:
        if plan_out is None:
            raise
        interrupted = _interrupted_plan(args, inputs, started)
        _write_output(lambda: write_plan(interrupted, plan_out), plan_out, "-o")
        raise KeyboardInterrupt(f"wrote {plan_out} (status interrupted)") from None
    m = plan.metrics
    print(f"{plan.status}: scene '{plan.scene}', strategy {plan.strategy}, cost {plan.cost}, seed {plan.seed}")
    if plan.status == "solved":
        print(f"  displaced: {', '.join(plan.displaced) if plan.displaced else 'nothing'}")
        print(f"  cost {m.cost:.3f}, walking distance {m.walk_distance:.2f} m, workload {m.workload:.2f}"
              f"{_walk_efficiency(m)}")
        if plan.walking is not None:
            print(f"  walking: {m.footsteps} footsteps, execution time {m.execution_time_s:.1f} s")
    else:
        print(f"  reason: {plan.reason}")
    print(f"  planning time {m.planning_time_s:.2f} s, sampler calls {sum(m.sampler_calls.values())}")
    if plan_out is not None:
        _write_output(lambda: write_plan(plan, plan_out), plan_out, "-o")
        print(f"wrote {plan_out}")
    if picture is not None:
        from envmanip_tamp.render.formats import render_file  # drawing libraries: only when drawing

        _write_output(lambda: render_file(inputs.scene, picture, plan=plan if plan.status == "solved" else None),
                      picture, "--render")
        print(f"wrote {picture}")
    return EXIT_OK if plan.status == "solved" else EXIT_NO_PLAN  # unsolvable, failed, timeout: 1


def _memory_limit(gb: float | None) -> float:
    """``--memory-limit`` (GB), checked; its default: a share of the memory available now."""
    from envmanip_tamp.samplers.memory_budget import default_memory_limit_gb

    if gb is None:
        return default_memory_limit_gb()
    if not (gb > 0 and gb != float("inf")):
        raise InputError.at("--memory-limit", f"not a positive number of GB: {gb}", expected="a memory limit > 0 GB")
    return gb


def _walk_efficiency(m) -> str:
    """``, walk efficiency 1.04 (worst walk 1.12)`` from a plan's metrics ('' if not recorded)."""
    if m.walk_efficiency is None:
        return ""
    worst = "" if m.walk_efficiency_max is None else f" (worst walk {m.walk_efficiency_max:.2f})"
    return f", walk efficiency {m.walk_efficiency:.2f}{worst}"


def _cmd_render(args: argparse.Namespace) -> int:
    from envmanip_tamp.inputs import load_inputs
    from envmanip_tamp.plan.reader import read_plan
    from envmanip_tamp.render.formats import output_format, render_file

    out = Path(args.output)
    suffix = output_format(out)  # the suffix picks the format; an unknown one: exit 2, nothing written
    _check_writable_output(out, "-o")  # an unwritable -o: exit 2 before any work
    if args.view == "3d" and suffix != ".png":
        raise InputError.at(out, "--view 3d draws a PNG still", field="--view",
                            expected="an OUT.png, or --view top with .html or .gif")
    if args.reachable_area and (args.view == "3d" or suffix != ".png"):
        raise InputError.at(out, "--reachable-area is drawn on the top view only", field="--view",
                            expected="--view top and an OUT.png")
    inputs = load_inputs(Path(args.domain), Path(args.scene))
    plan = read_plan(Path(args.plan)) if args.plan else None
    area = _reachable_area(inputs.scene) if args.reachable_area else None
    _write_output(lambda: render_file(inputs.scene, out, plan=plan, view=args.view, reachable_area=area),
                  out, "-o")
    print(f"wrote {out}")
    return EXIT_OK


def _reachable_area(scene):
    """The robot's reachable area, from the cache or built now with a progress bar."""
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
    from envmanip_tamp.samplers.reachable_area import load_or_build

    return load_or_build(PinocchioRobot(scene.robot), progress=_progress_bar("reachable area"))


def _progress_bar(label: str):
    """A progress callback ``(done, total)`` drawing a bar on stderr when it is a terminal."""
    if not sys.stderr.isatty():
        return None

    def show(done: int, total: int) -> None:
        width = 30
        filled = int(width * done / max(total, 1))
        sys.stderr.write(f"\r{label}: [{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return show


def _cmd_validate(args: argparse.Namespace) -> int:
    from envmanip_tamp.inputs import load_inputs
    from envmanip_tamp.plan.reader import read_plan
    from envmanip_tamp.validation import validate_plan

    inputs = load_inputs(Path(args.domain), Path(args.scene))
    plan = read_plan(Path(args.plan))
    if plan.scene != inputs.scene.name:
        raise InputError.at(args.plan, f"the plan is for scene '{plan.scene}'", field="scene",
                            expected=f"a plan for '{inputs.scene.name}'")
    violation = validate_plan(plan, inputs.scene)
    if violation is not None:
        print(f"invalid: {violation}")
        return EXIT_NO_PLAN
    print(f"valid: {len(plan.steps)} steps, displaced {', '.join(plan.displaced) or 'nothing'}")
    if args.physics:
        return _physics(inputs.scene, plan)
    return EXIT_OK


def _physics(scene, plan) -> int:
    """``validate --physics``: every walking step's joint trajectory tracked by position
    control in PyBullet's physics on a flat floor (`envmanip_tamp.walking.physics.replay`);
    exit 1 unless the robot stays upright in every one."""
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
    from envmanip_tamp.walking.physics import plan_step_motion, replay
    from envmanip_tamp.walking.steps import Footstep, carrying, stance_feet
    from envmanip_tamp.world.se2 import Pose2D

    params = scene.robot.walking
    walking = [(i, s) for i, s in enumerate(plan.steps) if getattr(s, "walking", None) is not None]
    if params is None or not walking:
        print("physics: the plan has no walking patterns to replay (solve it with --walking pattern)")
        return EXIT_NO_PLAN
    robot = PinocchioRobot(scene.robot)
    upright = True
    for i, step in walking:
        step_params = carrying(params) if step.action == "displace" else params
        footsteps = [Footstep(f.side, Pose2D(*f.pose), f.t) for f in step.walking.footsteps]
        motion = plan_step_motion(robot, step.trajectory, footsteps, stance_feet(Pose2D(*step.path[0]), params),
                                  step_params, step.walking.dt)
        report = replay(scene.robot, motion)
        ok = report.upright()
        upright = upright and ok
        print(f"physics: step {i} ({step.action}, {report.duration:.1f} s): {'upright' if ok else 'FELL OR SLID'}, "
              f"base height within {report.height_error * 100:.1f} cm of the plan's, "
              f"feet slid at most {report.slip * 100:.1f} cm")
    return EXIT_OK if upright else EXIT_NO_PLAN


def _bench_folder(path: str) -> Path:
    """The sweep's output folder, checked before any work (it is created later)."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError.at(out, "not a folder", field="-o", expected="a folder for the results")
    if not out.parent.is_dir():
        raise InputError.at(out, "its parent folder does not exist", field="-o",
                            expected="an existing parent folder")
    return out


def _bench_command(args: argparse.Namespace, strategies: Sequence[str], walk_planners: Sequence[str],
                   costs: Sequence[str]) -> str:
    """The sweep's command line, options spelled out, as the report quotes it."""
    words = ["envmanip", "bench", args.domain, *args.scenes, "--strategies", ",".join(strategies),
             "--walk-planners", ",".join(walk_planners), "--costs", ",".join(costs),
             "--seeds", str(args.seeds), "--time-limit", f"{args.time_limit:g}", "--jobs", str(args.jobs)]
    if args.executor != "local":
        words += ["--executor", args.executor] + (["--scheduler", args.scheduler] if args.scheduler else [])
    return " ".join([*words, "-o", args.output])


def _cmd_bench(args: argparse.Namespace) -> int:
    from envmanip_tamp.bench.executors import DaskExecutor, LocalExecutor, dask_available
    from envmanip_tamp.bench.report import write_report
    from envmanip_tamp.bench.results import ResultStore
    from envmanip_tamp.bench.runs import load_scenes, names_from_option, prepare_reachable_areas, run_matrix
    from envmanip_tamp.bench.summary import Ordering, TimeLimitSummary
    from envmanip_tamp.bench.sweep import pending_runs, run_sweep
    from envmanip_tamp.samplers.walk_planner_names import walk_planners
    from envmanip_tamp.strategies.registry import STRATEGIES
    from envmanip_tamp.symbolic.costs import COSTS

    strategies = names_from_option(args.strategies or ",".join(STRATEGIES), STRATEGIES, "--strategies",
                                   "strategy")
    walks = names_from_option(args.walk_planners, walk_planners(), "--walk-planners", "walk planner")
    costs = names_from_option(args.costs, COSTS, "--costs", "cost")
    if args.seeds < 1:
        raise InputError.at("--seeds", f"not a number of seeds: {args.seeds}", expected="at least 1")
    if not args.time_limit > 0:
        raise InputError.at("--time-limit", f"not a positive number of seconds: {args.time_limit}",
                            expected="a time limit > 0 s")
    if args.jobs < 1:
        raise InputError.at("--jobs", f"not a number of parallel runs: {args.jobs}", expected="at least 1")
    if args.scheduler and args.executor != "dask":
        raise InputError.at("--scheduler", "a scheduler is for the dask executor", expected="--executor dask")
    if args.executor == "dask" and not dask_available():
        raise InputError.at("--executor", "dask is not installed",
                            expected="pip install 'envmanip-tamp[dask]', or --executor local")
    out = _bench_folder(args.output)
    domain = Path(args.domain)
    scenes = load_scenes(domain, args.scenes)
    store = ResultStore.open(out, resume=args.resume)
    specs = run_matrix(domain, list(scenes), strategies, costs, range(args.seeds), args.time_limit, walks)

    out.mkdir(exist_ok=True)
    loaded = {ref.name: scene for ref, scene in scenes.items()}
    if args.scheduler is None:  # the runs are on this machine: build the reachable area once, here
        prepare_reachable_areas(loaded.values(), progress=_progress_bar("reachable area"))
    if args.executor == "dask":
        executor = DaskExecutor(args.scheduler, workers=args.jobs,
                                warm_up=(str(domain), tuple(ref.file for ref in scenes)))
    else:
        executor = LocalExecutor(args.jobs)
    bar = _progress_bar("bench")
    todo = len(pending_runs(specs, store))
    if bar is not None and todo:
        bar(0, todo)
    summary = run_sweep(specs, store, executor,
                        on_row=None if bar is None else lambda done, total, row: bar(done, total))
    skipped = f", {summary.skipped} already in {out / 'results.json'}" if summary.skipped else ""
    print(f"bench: {summary.describe()}{skipped}, wall time {summary.wall_time_s:.1f} s")
    print(TimeLimitSummary.of(store.rows).describe())
    ordering = Ordering.of(store.rows, loaded, strategies, costs, walks)
    files = write_report(out, store.rows, loaded, ordering,
                         command=_bench_command(args, strategies, walks, costs))
    print(f"wrote {out / 'results.csv'}, {out / 'results.json'}, {files[0]}, {files[1]} "
          f"and {len(files) - 2} plots")
    return EXIT_OK


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "solve": _cmd_solve,
    "validate": _cmd_validate,
    "check": _cmd_check,
    "render": _cmd_render,
    "bench": _cmd_bench,
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="envmanip",
        description="Environment manipulation planning for humanoid robots (Okada et al., IROS 2004).",
    )
    parser.add_argument("--version", action="version", version=f"envmanip-tamp {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("-q", "--quiet", action="store_true", help="only errors")
    verbosity.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    from envmanip_tamp.samplers.walk_planner_names import LATTICE, walk_planners
    from envmanip_tamp.strategies.registry import STRATEGIES
    from envmanip_tamp.strategies.walking_modes import WALKING_MODES
    from envmanip_tamp.symbolic.costs import COSTS

    solve = sub.add_parser("solve", help="plan: which objects to displace, where, and how")
    solve.add_argument("domain", metavar="DOMAIN", help="PDDL domain file (domains/envmanip.pddl)")
    solve.add_argument("scene", metavar="SCENE", help="scene YAML file")
    solve.add_argument("--strategy", choices=list(STRATEGIES), default="task-graph",
                       help="search strategy (default: task-graph)")
    solve.add_argument("--cost", choices=list(COSTS), default="distance",
                       help="cost criterion (default: distance)")
    solve.add_argument("--walk-planner", choices=list(walk_planners()), default=LATTICE,
                       help="walking paths: the configuration lattice (default) or an OMPL planner")
    solve.add_argument("--walking", choices=list(WALKING_MODES), default=None,
                       help="footsteps, walking patterns and whole-body walking motions on every walk "
                            "(pattern; the default for --cost time) or base paths only (none, the default)")
    solve.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    solve.add_argument("--time-limit", type=float, default=60.0, metavar="S",
                       help="planning time limit in seconds (default: 60)")
    solve.add_argument("--memory-limit", type=float, default=None, metavar="GB",
                       help="bound on planning memory in GB (2^30 bytes); a floor needing more is refused "
                            "(default: half the memory available when the run starts)")
    solve.add_argument("-o", "--output", metavar="PLAN.json", help="write the plan (whatever its status)")
    solve.add_argument("--render", metavar="PLAN.png|.html|.gif",
                       help="draw the plan: .png top-down map, .html 3-D replay, .gif animation")

    validate = sub.add_parser("validate", help="replay a plan and check it")
    validate.add_argument("domain", metavar="DOMAIN", help="PDDL domain file")
    validate.add_argument("scene", metavar="SCENE", help="scene YAML file")
    validate.add_argument("plan", metavar="PLAN.json", help="the plan to check")
    validate.add_argument("--physics", action="store_true",
                          help="also replay every walking step in PyBullet's physics: the robot must stay "
                               "upright (base within 5 cm of its height, feet sliding at most 2 cm)")

    check = sub.add_parser("check", help="parse and validate a domain and a scene")
    check.add_argument("domain", metavar="DOMAIN", help="PDDL domain file (domains/envmanip.pddl)")
    check.add_argument("scene", metavar="SCENE", help="scene YAML file")

    render = sub.add_parser("render", help="draw a scene (and a plan): PNG map, HTML 3-D replay or GIF")
    render.add_argument("scene", metavar="SCENE", help="scene YAML file")
    render.add_argument("--plan", metavar="PLAN.json", help="a plan to draw over the scene")
    render.add_argument("-o", "--output", metavar="OUT.png|.html|.gif", required=True,
                        help="the file to write; its suffix picks the format: .png still, "
                             ".html 3-D replay (one offline page), .gif animated replay")
    render.add_argument("--view", choices=RENDER_VIEWS, default="top",
                        help="for .png: top: top-down map (default); 3d: PyBullet camera view with the robot")
    render.add_argument("--reachable-area", action="store_true",
                        help="draw the hands' reachable area around the robot at its start (paper Fig. 6)")
    render.add_argument("--domain", metavar="DOMAIN", default=None,
                        help="domain declaring the scene's object types (default: the shipped one)")

    from envmanip_tamp.bench.executors import EXECUTORS

    bench = sub.add_parser("bench", help="sweep scenes x strategies x walk planners x costs x seeds: "
                                         "results and a report")
    bench.add_argument("domain", metavar="DOMAIN", help="PDDL domain file (domains/envmanip.pddl)")
    bench.add_argument("scenes", metavar="SCENE", nargs="+", help="scene YAML files")
    bench.add_argument("--strategies", metavar="LIST", default=None,
                       help=f"comma-separated strategies (default: all, {','.join(STRATEGIES)})")
    bench.add_argument("--walk-planners", metavar="LIST", default=LATTICE,
                       help=f"comma-separated walking planners of {','.join(walk_planners())} "
                            f"(default: {LATTICE})")
    bench.add_argument("--costs", metavar="LIST", default="distance,workload",
                       help=f"comma-separated cost criteria of {','.join(COSTS)} "
                            "(default: distance,workload)")
    bench.add_argument("--seeds", metavar="N", type=int, default=1, help="seeds 0..N-1 per run (default: 1)")
    bench.add_argument("--time-limit", metavar="S", type=float, default=60.0,
                       help="planning time limit of each run in seconds (default: 60)")
    bench.add_argument("--jobs", metavar="J", type=int, default=1,
                       help="runs at once, each in its own process (default: 1)")
    bench.add_argument("--executor", choices=EXECUTORS, default="local",
                       help="local processes (default), or a Dask distributed cluster")
    bench.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="the Dask scheduler (tcp://host:8786); without it a local cluster of J workers")
    bench.add_argument("--resume", action="store_true", help="keep the runs already in DIR, do the others")
    bench.add_argument("-o", "--output", metavar="DIR", required=True,
                       help="folder for results.csv/json, report.md/html and the plots")

    for p in (solve, validate, check, render, bench):
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
        # -q/-v after the command too (contract: `envmanip solve ... [-q|-v]`)
        local = p.add_mutually_exclusive_group()
        local.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help="only errors")
        local.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS, help="more log output")
    return parser


def _configure_logging(args: argparse.Namespace) -> None:
    level = logging.ERROR if args.quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s: %(name)s: %(message)s", stream=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (130 after Ctrl-C, whenever it comes)."""
    try:
        return _run(argv)
    except KeyboardInterrupt as stop:
        note = f": {stop.args[0]}" if stop.args else ""
        print(f"interrupted (Ctrl-C){note}", file=sys.stderr)
        return EXIT_INTERRUPTED


def _out_of_memory(args: argparse.Namespace, exc: MemoryError) -> str:
    """The one line for a run that ran out of memory: what ran out, and what to change."""
    what = " ".join(str(exc).split()) or "an allocation failed"
    where = getattr(args, "scene", None) or getattr(args, "plan", None) or "envmanip"
    return (f"error: {where}: out of memory during '{args.command}': {what} (expected a smaller floor "
            "(the scene's 'bounds'), a coarser planning grid, or more free memory)")


@contextlib.contextmanager
def _interrupts_deferred() -> Iterator[list[int]]:
    """Hold SIGINT back during the block; the list yielded gets an entry if one came.

    The start-up imports take a second or two: a Ctrl-C then is acted on once the
    arguments are parsed, so that `solve -o` can still write its ``interrupted`` plan.
    Outside the main thread (where handlers cannot be set) nothing is deferred.
    """
    pending: list[int] = []
    try:
        previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    except ValueError:
        yield pending
        return
    try:
        yield pending
    finally:
        signal.signal(signal.SIGINT, previous)


def _run(argv: Sequence[str] | None) -> int:
    """`main` without its Ctrl-C handling."""
    with _interrupts_deferred() as pending:  # start-up: Ctrl-C waits until the arguments are known
        parser = build_parser()
        args = parser.parse_args(argv)
    args.interrupted_at_start = bool(pending)
    if pending and args.command != "solve":
        raise KeyboardInterrupt
    if getattr(args, "domain", "unset") is None:
        args.domain = str(_default_domain())
    _configure_logging(args)
    try:
        return COMMANDS[args.command](args)
    except InputError as exc:
        if args.debug:
            raise
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except EnvmanipError as exc:
        if args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError as exc:  # numpy's _ArrayMemoryError too: a problem too large for this machine
        if args.debug:
            raise
        print(_out_of_memory(args, exc), file=sys.stderr)
        return EXIT_BAD_INPUT
