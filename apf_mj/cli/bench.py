"""``apf-mj bench``: every world of some suites (or the BARN worlds) with every method, scored."""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from apf_mj import stops
from apf_mj.bench.records import RunRecord
from apf_mj.cli import common
from apf_mj.errors import InputError, one_line
from apf_mj.model.resources import shipped_robots, suite_names
from apf_mj.nav.methods import METHOD_NAMES
from apf_mj.nav.policy_spec import check_policies
from apf_mj.sim.config import RunConfig

if TYPE_CHECKING:
    from apf_mj.bench.barn import Selection


def _selection(text: str) -> Selection:
    from apf_mj.bench.barn import parse_worlds

    try:
        return parse_worlds(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``bench`` and its options."""
    parser = commands.add_parser(
        "bench", help="run every world x method in parallel, score the runs, write a report",
        description="Run every world of the suites with every method, in parallel over "
                    "processes; score each run against the known world; write runs.csv, "
                    "runs.json, report.md and pictures (with the plot extra).")
    parser.set_defaults(handler=execute)
    parser.add_argument("target", nargs="*", metavar="barn DIR",
                        help="'barn DIR' runs the BARN worlds in DIR with the challenge's "
                             "protocol instead of suites, with the barn profile unless "
                             "--profile says otherwise (--profile none: the paper's parameters)")
    parser.add_argument("--worlds", type=_selection, default=None, metavar="I,J,K",
                        help="with barn: only these world indices (e.g. 1,2,3 or 1-49); a "
                             "range skips the indices that have no world, with a note")
    parser.add_argument("--suite", action="append", type=common.suite, default=None,
                        metavar="NAME_OR_FOLDER",
                        help=f"a suite ({', '.join(suite_names())}), a folder of worlds or a "
                             "world file; repeatable (default: all)")
    parser.add_argument("--methods", type=common.methods, default=None,
                        metavar="M1,M2", help=f"comma-separated methods, each "
                                              f"{', '.join(METHOD_NAMES)} or a learned policy "
                                              "policy:PATH.zip or policy:MODULE:FUNCTION "
                                              f"(default: {','.join(METHOD_NAMES)}; escape "
                                              "with barn)")
    parser.add_argument("--jobs", type=common.count, default=None, metavar="N",
                        help="worker processes (default: the number of cores)")
    parser.add_argument("--out", type=common.path, default=None, metavar="DIR",
                        help="output folder (default: logs/bench-<UTC time>)")
    common.add_robot_option(parser, "diffbot; jackal with barn")
    common.add_settings_options(parser)
    defaults = RunConfig()
    parser.add_argument("--time-limit", type=common.positive, default=defaults.time_limit,
                        metavar="S", help=f"simulated-time limit per run [s] "
                                          f"(default: {defaults.time_limit:g})")
    parser.add_argument("--sense-every-step", action="store_true",
                        help="evaluate the sensors at every physics step, as MuJoCo does "
                             "by default, instead of only before each controller update "
                             "(the same results, slower: for checking that)")
    parser.add_argument("--no-plots", action="store_true",
                        help="skip the pictures even if matplotlib is installed")
    parser.add_argument("--json", action="store_true",
                        help="print the summary and every run as one JSON object")


def execute(args: argparse.Namespace) -> int:
    """Plan, run, score and report the bench."""
    import mujoco

    from apf_mj._version import __version__
    from apf_mj.bench import outputs, suite

    barn = bool(args.target)
    if barn and args.profile is None:
        args.profile = "barn"  # the setup tuned for the benchmark; --profile none for the paper's
    settings = common.settings(args)
    profile = args.profile or common.NO_PROFILE
    if barn and (len(args.target) != 2 or args.target[0] != "barn"):
        hint = ("; a suite, a folder of worlds or a world file is --suite "
                f"{shlex.quote(args.target[0])}"
                if len(args.target) == 1 and args.target[0] != "barn" else "")
        raise InputError(f"bench: expected 'barn DIR', got {' '.join(args.target)!r}{hint}")
    if barn and args.suite:
        raise InputError("bench barn: --suite does not go with barn DIR")
    if not barn and args.worlds is not None:
        raise InputError("bench: --worlds goes with barn DIR")
    methods = args.methods or (["escape"] if barn else list(METHOD_NAMES))
    with common.option("--methods"):
        check_policies(methods)  # a policy that does not load: refused before any run
    robot = common.robot_file(args, shipped_robots()["jackal"] if barn else None)
    if barn:
        from apf_mj.bench.barn import select_worlds, skipped_note

        folder = Path(common.not_empty(args.target[1], "bench barn", "the BARN worlds' folder"))
        if folder.exists() and not folder.is_dir():
            raise InputError(f"bench barn {folder}: is a file; give the folder of the BARN "
                             "worlds (world_0.world, ...)")
        select_worlds(folder)  # the folder and its worlds, before --worlds is looked at
        with common.option("--worlds"):
            _, skipped = select_worlds(folder, args.worlds)  # before any output folder is made
        if skipped:
            print(f"apf-mj: {skipped_note(skipped, folder)}", file=sys.stderr)
        given = args.out is not None and args.out.is_dir()
        out = common.output_folder(args.out, "bench-barn")
        try:
            plan = suite.plan_barn(folder, args.worlds, out / "worlds", robot, methods,
                                   settings, args.sense_every_step,
                                   warn=lambda text: print(f"apf-mj: {text}", file=sys.stderr))
        except BaseException:
            # A world or path file that is missing or bad: leave no half-made bench folder.
            shutil.rmtree(out / "worlds", ignore_errors=True)
            common.release_folders()
            if not given:
                out.rmdir()
            raise
    else:
        config = RunConfig(time_limit=args.time_limit, sense_every_step=args.sense_every_step)
        with common.option("--suite", " "):
            plan = suite.plan_suites(args.suite or ["all"], robot, methods, settings, config)
        out = common.output_folder(args.out, "bench")
    workers = common.workers_for(args.jobs, len(plan.jobs), "bench")
    started = time.perf_counter()
    finished: dict[int, RunRecord | list[RunRecord]] = {}
    previous = stops.install(common.raise_interrupt)
    try:
        records = suite.run_plan(plan, workers, progress=sys.stderr.isatty(),
                                 on_result=lambda i, record: finished.__setitem__(i, record))
    except KeyboardInterrupt as exc:
        # The pool's workers are ended; the runs that finished are reported, no pictures.
        kept = [r for r in suite.flatten([finished[i] for i in sorted(finished)])
                if r.status != "interrupted"]
        if kept:
            outputs.write_outputs(out, plan, kept, {
                "title": plan.title, "command": common.command_line("bench"),
                "interrupted": str(exc) or "SIGINT", "jobs": workers, "methods": methods,
                "worlds": len(plan.jobs) // len(methods), "robot": str(robot),
                "wall_time": time.perf_counter() - started, "apf_mj_version": __version__,
                "mujoco_version": mujoco.__version__, "settings": plan.settings,
                "profile": profile}, plots_wanted=False)
        print(f"apf-mj: bench interrupted: {len(kept)} of {len(plan.jobs)} runs finished"
              + (f"; their records are in {out}" if kept else ""), file=sys.stderr)
        return stops.exit_code(str(exc))
    finally:
        stops.restore(previous)
    wall = time.perf_counter() - started
    meta = {
        "title": plan.title, "command": common.command_line("bench"),
        "worlds": len(plan.jobs) // len(methods), "jobs": workers, "wall_time": wall,
        "apf_mj_version": __version__, "mujoco_version": mujoco.__version__,
        "robot": str(robot), "methods": methods, "settings": plan.settings,
        "profile": profile,
    }
    if plan.fleet:
        from apf_mj.bench.fleet_report import fleet_summary

        meta["fleet"] = fleet_summary(records, methods)
    common.say_if_no_plots(args.no_plots)
    summary = outputs.write_outputs(out, plan, records, meta, not args.no_plots)
    if args.json:
        print(json.dumps({"out": str(out), "meta": meta, "summary": summary,
                          "runs": [{k: v for k, v in r.to_dict().items() if k != "trail"}
                                   for r in records]}))
        return 0
    print(f"{len(records)} runs in {wall:.1f} s with {workers} jobs, profile {profile} -> "
          f"{one_line(str(out))}/report.md")
    if barn:
        for method, parts in meta["barn"].items():
            for part, b in parts.items():
                if b["worlds"]:
                    mean = "-" if b["mean_time"] is None else f"{b['mean_time']:.1f}"
                    print(f"  {method:<9} {part:<9} {b['worlds']:>4} worlds  success "
                          f"{b['success']:.3f}  collision {b['collision']:.3f}  timeout "
                          f"{b['timeout']:.3f}  mean time {mean} s  score {b['score']:.4f}")
        return 0
    print(f"  {'method':<10} {'reached':>9} {'collisions':>10} {'stuck':>6} {'timeouts':>8} "
          f"{'median path ratio':>18}")
    for method in methods:
        s = summary[method]
        ratio = s["median_path_ratio"]
        print(f"  {method:<10} {s['reached']:>4}/{s['runs']:<4} {s['collisions']:>10} "
              f"{s['stuck']:>6} {s['timeouts']:>8} "
              f"{'-' if ratio is None else f'{ratio:.2f}':>18}")
    if plan.fleet:
        print(f"  multi-robot runs: {'method':<10} {'all arrived':>12} {'collision':>9} "
              f"{'at fault':>8} {'deadlock':>8}")
        for method, f in meta["fleet"].items():
            print(f"  {'':<18}{method:<10} {f['all_reached']:>6}/{f['runs']:<5} "
                  f"{f['collision']:>9} {f['at_fault']:>8} {f['deadlock']:>8}")
    return 0
