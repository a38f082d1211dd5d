"""``apf-mj sweep``: parameter grids x methods x worlds x seeds, locally or on Ray, resumable."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from apf_mj import stops
from apf_mj.cli import common
from apf_mj.cli.parser import given
from apf_mj.errors import InputError, one_line
from apf_mj.model.resources import suite_names
from apf_mj.nav.methods import METHOD_NAMES
from apf_mj.nav.policy_spec import check_policies
from apf_mj.outputs import WriteFailed
from apf_mj.sim.config import RunConfig


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``sweep`` and its options."""
    parser = commands.add_parser(
        "sweep", help="sweep parameter values x method x world, locally or on Ray",
        description="Run every combination of --grid values x method x world (x seed), each "
                    "as in apf-mj bench, on this machine's process pool or as Ray tasks. "
                    "Records are appended to runs.jsonl as they finish, so --resume DIR "
                    "finishes an interrupted sweep; the output folder gets runs.csv, "
                    "runs.json, report.md with a table per parameter pair, and a heat map per "
                    "pair (plot extra).")
    parser.set_defaults(handler=execute)
    parser.add_argument("--suite", action="append", type=common.suite, default=None,
                        metavar="NAME_OR_FOLDER",
                        help=f"a suite ({', '.join(suite_names())}), a folder of worlds or a "
                             "world file; repeatable (default: all)")
    parser.add_argument("--methods", type=common.methods, default=None, metavar="M1,M2",
                        help=f"comma-separated methods (default: {','.join(METHOD_NAMES)})")
    parser.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2",
                        help="a parameter and its values, e.g. --grid eta=1,2,4 "
                             "(repeatable; every combination is run)")
    parser.add_argument("--seeds", type=common.count, default=1, metavar="N",
                        help="runs per combination, each from a start offset by its seed "
                             "(seed 0: the world's start; default: 1)")
    parser.add_argument("--jobs", type=common.count, default=None, metavar="N",
                        help="worker processes, or CPUs of a local Ray instance "
                             "(default: the number of cores)")
    parser.add_argument("--batch", type=common.count, default=1, metavar="N",
                        help="step up to N runs of a field method (classic, modified) "
                             "together in one worker, with one vectorised controller; "
                             "the same records, less Python per run (default: 1)")
    parser.add_argument("--executor", choices=("local", "ray"), default="local",
                        help="local process pool (default) or Ray tasks (the ray extra)")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="with --executor ray: the cluster to join (auto, HOST:PORT, "
                             "ray://HOST:PORT); without it a local instance is started")
    parser.add_argument("--out", type=common.path, default=None, metavar="DIR",
                        help="output folder (default: logs/sweep-<UTC time>)")
    parser.add_argument("--resume", type=common.path, default=None, metavar="DIR",
                        help="finish the sweep in DIR: run only what its runs.jsonl "
                             "does not hold")
    common.add_robot_option(parser)
    common.add_settings_options(parser)
    defaults = RunConfig()
    parser.add_argument("--time-limit", type=common.positive, default=defaults.time_limit,
                        metavar="S", help=f"simulated-time limit per run [s] "
                                          f"(default: {defaults.time_limit:g})")
    parser.add_argument("--record", action="store_true",
                        help="record every run to its own MCAP file under DIR/recordings")
    parser.add_argument("--no-plots", action="store_true",
                        help="skip the heat maps even if matplotlib is installed")
    parser.add_argument("--json", action="store_true",
                        help="print the summary and the pair tables as one JSON object")


def _plan(args: argparse.Namespace):
    from apf_mj.bench import suite
    from apf_mj.bench.sweep import Grid, Plan

    if not args.grid:
        raise InputError("sweep: give at least one --grid NAME=V1,V2,...")
    with common.option("--grid", " "):
        grid = Grid.parse(args.grid)
    swept = {name for name, _ in grid.axes} & {name for name, _ in args.overrides}
    if swept:
        raise InputError(f"--set {sorted(swept)[0]}: also swept by --grid; give it in one of "
                         "them")
    robot = common.robot_file(args).resolve()
    with common.option("--methods"):
        check_policies(args.methods or ())  # a policy that does not load: refused at once
    with common.option("--suite", " "):
        worlds = tuple(w.resolve() for w in suite.resolve_suites(args.suite or ["all"]))
    # Planning the runs loads every world, so a bad one stops the sweep before any run.
    return Plan(worlds, robot, tuple(args.methods or METHOD_NAMES), grid, args.seeds,
                tuple(common.settings(args).overrides().items()), args.time_limit, args.record)


PLAN_OPTIONS = (("suite", "--suite"), ("methods", "--methods"), ("seeds", "--seeds"),
                ("robot", "--robot"), ("overrides", "--set"), ("profile", "--profile"),
                ("time_limit", "--time-limit"), ("record", "--record"))
"""The options that plan a sweep besides ``--grid``, by ``dest``: ``sweep.json`` holds them."""


def _check_resumed_alone(args: argparse.Namespace, out: Path) -> None:
    """Refuse an option of the plan given to ``--resume`` without ``--grid``: it would be lost.

    With ``--grid`` the sweep given is planned and must be the one there; without it the plan
    is read from the folder, and an option that plans (``--methods escape``) has no say.
    """
    from apf_mj.bench.resume import PLAN_FILE

    for dest, name in PLAN_OPTIONS:
        value = getattr(args, dest)
        if given(args, dest) or (isinstance(value, (list, bool)) and value):
            raise InputError(f"{name} with --resume {out} would be ignored: that sweep is "
                             f"planned in its {PLAN_FILE}; give the folder alone to "
                             "finish it, or the whole sweep with its --grid to check it")


def _check_batch(batch: int, methods: tuple[str, ...]) -> None:
    """Refuse ``--batch`` over methods of which none runs batched: it would do nothing."""
    from apf_mj.sim.batch import batchable_method

    if batch > 1 and not any(batchable_method(m) for m in methods):
        raise InputError(f"--batch steps runs of a field method (classic, modified) together; "
                         f"the sweep's methods ({', '.join(methods)}) have none, so it would do "
                         "nothing: drop --batch or add a field method")


def execute(args: argparse.Namespace) -> int:
    """Plan or resume the sweep, run what is missing, write the outputs."""
    import mujoco

    from apf_mj._version import __version__
    from apf_mj.bench import executors, pairs, resume

    if args.address is not None and args.executor != "ray":
        raise InputError("--address goes with --executor ray")
    if args.executor == "ray":
        executors.check_ray(args.address)  # before any output folder is made
    if args.resume is not None:
        out = args.resume
        if args.out is not None and args.out.resolve() != out.resolve():
            raise InputError(f"--resume {out} and --out {args.out} name different folders")
        if not args.grid:
            _check_resumed_alone(args, out)
        with common.option("--resume"):
            plan = resume.resume_plan(out, _plan(args) if args.grid else None)
        _check_batch(args.batch, plan.methods)
        common.claim_folder(out, "--resume")
        runs = plan.runs(out)
    else:
        plan = _plan(args)
        _check_batch(args.batch, plan.methods)  # before the output folder is made
        given = args.out is not None and args.out.is_dir()
        out = common.output_folder(args.out, "sweep")
        try:
            resume.save_plan(out, plan)
            runs = plan.runs(out)  # loads every world: a bad one leaves no half-made folder
        except BaseException:
            (out / resume.PLAN_FILE).unlink(missing_ok=True)
            common.release_folders()
            if not given:
                out.rmdir()
            raise
    log = resume.ResultLog(out / resume.LOG_FILE)
    done, todo = resume.pending(runs, log)
    log.rewrite(done)
    workers = common.workers_for(args.jobs, len(todo), "sweep")
    if not args.json:
        combos = len(plan.grid.points())
        print(f"sweep: {combos} parameter sets x {len(plan.methods)} methods x "
              f"{len(plan.worlds)} worlds x {plan.seeds} seeds = {len(runs)} runs; "
              f"{len(done)} done, {len(todo)} to run on {args.executor} ({workers} workers)",
              flush=True)
    started = time.perf_counter()
    previous = stops.install(common.raise_interrupt)
    try:
        executed = executors.execute(runs, todo, log, args.executor, workers, args.address,
                                     progress=sys.stderr.isatty(), batch=args.batch)
    except WriteFailed as exc:
        # Every record before the one that failed is whole in the log: resume runs the rest.
        raise WriteFailed(f"{exc}; {len(log.read())} of {len(runs)} runs are in {log.path}; "
                          f"finish with: apf-mj sweep --resume {out}") from None
    except KeyboardInterrupt as exc:
        finished = len(log.read())
        print(f"apf-mj: sweep interrupted: {finished} of {len(runs)} runs are in {log.path}; "
              f"finish with: apf-mj sweep --resume {out}", file=sys.stderr)
        return stops.exit_code(str(exc))
    finally:
        stops.restore(previous)
    wall = time.perf_counter() - started
    records = resume.ordered(runs, log.read())
    meta = {
        "kind": "sweep", "title": ", ".join(f"{k}={','.join(f'{v:g}' for v in vs)}"
                                            for k, vs in plan.grid.axes),
        "shape": f"{len(plan.grid.points())} parameter sets x {len(plan.methods)} methods x "
                 f"{len(plan.worlds)} worlds x {plan.seeds} seeds",
        "command": common.command_line("sweep"),
        "worlds": len(plan.worlds), "jobs": workers, "executor": args.executor,
        "batch": args.batch,
        "address": args.address, "wall_time": wall, "runs_this_time": executed,
        "apf_mj_version": __version__, "mujoco_version": mujoco.__version__,
        "robot": str(plan.robot), "methods": list(plan.methods), "settings": plan.settings(),
        "plan": plan.to_dict(),
    }
    common.say_if_no_plots(args.no_plots)
    result = pairs.write_outputs(out, plan, records, meta, not args.no_plots)
    if args.json:
        print(json.dumps({"out": str(out), "meta": meta, **result}))
        return 0
    print(f"{len(records)} runs ({executed} this time, {wall:.1f} s) -> "
          f"{one_line(str(out))}/report.md")
    for line in pairs.tables_markdown(result["pairs"])[4:]:
        print(f"  {line}" if line else "")
    return 0
