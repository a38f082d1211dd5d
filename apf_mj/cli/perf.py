"""``apf-mj perf``: how close a run comes to the cost of its physics (a benchmark)."""

from __future__ import annotations

import argparse
import json
import re
import tempfile
from collections.abc import Callable
from pathlib import Path

from apf_mj.cli import common
from apf_mj.errors import InputError
from apf_mj.model.resources import builtin_worlds
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import Settings, controller_for

MAX_DURATION = 1e6
"""The longest ``--duration`` [s]: eleven days simulated, days of a benchmark's time."""
MIN_DURATION = 0.1
"""The shortest ``--duration`` or ``--long`` [s]: five controller updates at 50 Hz (a
shorter one measured no steps, and the ratios divided by zero)."""


LONG_RUN = 1800.0
"""The default ``--long`` [s]: half an hour simulated, long enough for memory to settle."""


MAX_REPEATS = 100
"""The most ``--repeats``: each repeats every case, so 100 is hours of a shared machine."""
MAX_BATCH = 64
"""The most runs of ``--batch``: each run loads its world twice, some 10 MB each time."""


def _duration(text: str) -> float:
    """``--duration`` or ``--long`` [s]: from :data:`MIN_DURATION` to :data:`MAX_DURATION`."""
    value = common.positive(text)
    if value < MIN_DURATION:
        raise argparse.ArgumentTypeError(f"at least {MIN_DURATION:g} s, got {text!r}")
    if value > MAX_DURATION:
        raise argparse.ArgumentTypeError(f"at most {MAX_DURATION:g} s, got {text!r}")
    return value


def _at_most(most: int) -> Callable[[str], int]:
    """An option type: a whole number from 1 to ``most``."""
    def parse(text: str) -> int:
        value = common.count(text)
        if value > most:
            raise argparse.ArgumentTypeError(f"at most {most}, got {value}")
        return value
    return parse


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``perf`` and its options."""
    parser = commands.add_parser(
        "perf", help="measure how close a run comes to the cost of its physics",
        description="Measure, in one process on one compiled world and robot, the physics "
                    "floor (sensors only at the control rate, constant commands), the naive "
                    "case (every sensor every step), and the full loop without and with "
                    "recording; print steps per second, real-time factors and ratios. A "
                    "benchmark: its numbers depend on the machine.")
    parser.set_defaults(handler=execute)
    parser.add_argument("--world", default=common.DEFAULT_WORLD, metavar="PATH",
                        help=f"world file or built-in name, or a BARN world_N.world (converted "
                             f"with the challenge's start and goal; default: "
                             f"{common.DEFAULT_WORLD})")
    common.add_robot_option(parser)
    parser.add_argument("--method", type=common.method, default="modified", metavar="NAME",
                        help="method of the full loop (default: modified)")
    parser.add_argument("--duration", type=_duration, default=20.0, metavar="S",
                        help=f"simulated time per repeat [s] (default: 20; {MIN_DURATION:g} to "
                             f"{MAX_DURATION:g})")
    parser.add_argument("--repeats", type=_at_most(MAX_REPEATS), default=3, metavar="N",
                        help=f"repeats per case; the median is kept (default: 3; at most "
                             f"{MAX_REPEATS})")
    parser.add_argument("--batch", type=_at_most(MAX_BATCH), default=0, metavar="N",
                        help="also run N runs (eta 1..4) one by one and batched, and "
                             f"compare their throughput (field methods only; at most "
                             f"{MAX_BATCH})")
    parser.add_argument("--scaling", action="store_true",
                        help="also measure cost and peak memory with 36/180/360 rays and "
                             "10/100/1000 obstacles, and memory over a long recorded run")
    parser.add_argument("--long", type=_duration, default=None, metavar="S",
                        help="simulated length of the long run of --scaling [s] "
                             f"(default: {LONG_RUN:g}; {MIN_DURATION:g} to {MAX_DURATION:g})")
    common.add_settings_options(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def execute(args: argparse.Namespace) -> int:
    """Measure and print the cases asked for."""
    if args.long is not None and not args.scaling:  # else ignored without a word
        raise InputError("--long is the length of --scaling's long run; add --scaling, or "
                         "drop --long")
    args.long = LONG_RUN if args.long is None else args.long
    settings = common.settings(args)
    robot = common.robot_file(args)
    if args.batch and args.method == "escape":
        raise InputError("--batch: method escape cannot run batched; use --method modified "
                         "or classic")
    with tempfile.TemporaryDirectory(prefix="apf-mj-perf-") as scratch:
        world = _world(args.world, Path(scratch))
        return _measure(args, world, robot, settings)


def _world(text: str, scratch: Path) -> Path:
    """The world to measure: a file or built-in name, or a BARN world converted.

    A BARN ``world_N.world`` is converted into ``scratch`` with the challenge's start and goal.

    Raises:
        InputError: The world is missing, or an SDF world other than BARN's.
    """
    path = Path(text)
    if path.suffix.lower() not in (".world", ".sdf"):
        return common.resolve_world(text)
    from apf_mj.bench import barn
    from apf_mj.model.sdf import convert

    if not path.is_file():
        raise InputError(f"world file {text}: no such file")
    if not re.fullmatch(r"world_\d+\.world", path.name):
        raise InputError(f"world file {text}: an SDF world other than BARN's world_N.world has "
                         "no start and goal; convert it first with 'apf-mj world import-sdf "
                         f"{text} -o OUT.xml --start=X,Y,YAW --goal=X,Y'")
    target = scratch / f"{path.stem}.xml"
    convert(path, target, barn.START, barn.GOAL)
    return target


def _measure(args: argparse.Namespace, world: Path, robot: Path, settings: Settings) -> int:
    from apf_mj.bench.perf import measure
    from apf_mj.bench.scaling import measure_batch, scaling
    from apf_mj.cli.run import check_map

    scenario = load_scenario(world, robot)
    # As a run is: a map that fits the world, before anything is measured.
    check_map(scenario, controller_for(scenario.robot, args.method, settings))
    result = measure(scenario, args.duration, args.repeats, args.method, settings)
    if args.batch:
        result["batch"] = measure_batch(world, robot, args.batch, args.duration, args.method)
    if args.scaling:
        say = None if args.json else (lambda case: print(f"  scaling: {case} ...", flush=True))
        result["scaling"] = scaling(robot, world, builtin_worlds()["empty"],
                                    min(args.duration, 10.0), args.method, args.long, say)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{result['world']}: {result['obstacles']} obstacles, {result['rays']} rays, "
          f"{args.method}, {args.duration:g} s simulated x {args.repeats} (median)")
    names = {"floor": "physics floor", "naive": "naive (sensors every step)",
             "trajectory": "  floor on the run's own path",
             "full": "full loop", "full_recording": "full loop + recording",
             "full_recording_inline": "  recorded in the run's process"}
    for key, label in names.items():
        case = result[key]
        print(f"  {label:<28} {case['steps_per_second']:>9.0f} steps/s "
              f"{case['realtime_factor']:>7.1f}x real time")
    print(f"  full / floor {result['ratio_full_vs_floor']:.2f}, full + recording / floor "
          f"{result['ratio_full_recording_vs_floor']:.2f} (in the run's process "
          f"{result['ratio_full_recording_inline_vs_floor']:.2f}), full / naive "
          f"{result['ratio_full_vs_naive']:.2f}; full / the floor on its own path "
          f"{result['ratio_full_vs_trajectory']:.2f}")
    print(f"  in CPU time of the run's process: full / floor "
          f"{result['cpu_ratio_full_vs_floor']:.2f}, full + recording / floor "
          f"{result['cpu_ratio_full_recording_vs_floor']:.2f}")
    parts = "".join(f"{part} {us:.0f} + " for part, us in result["update_parts_us"].items())
    print(f"  per controller update, above the floor: {result['controller_us_per_update']:.0f} us"
          f" = {parts}the rest of the loop "
          f"{result['loop_us_per_update']:.0f} (the physics of the run's own path: "
          f"{result['trajectory_us_per_update']:+.0f} against the floor's); recording "
          f"{result['recording_us_per_update']:.0f}"
          f" us more with a recording process, {result['recording_inline_us_per_update']:.0f} us"
          " in the run's process")
    if result.get("update_plans_us"):
        plans = result["update_plans_us"]
        print(f"  of the controller, planning {plans:.0f} us, the rest "
              f"{result['update_parts_us']['controller'] - plans:.0f} us")
    topics = ", ".join(f"{topic} {us:.0f}"
                       for topic, us in result["recording_us_per_topic"].items())
    print(f"  recording's work per update, topic by topic [us]: {topics}")
    if args.batch:
        b = result["batch"]
        same = "identical outcomes" if b["identical_outcomes"] else "OUTCOMES DIFFER"
        print(f"  {b['runs']} runs one by one {b['single_steps_per_second']:.0f} steps/s, "
              f"batched on {b['threads']} threads {b['batch_steps_per_second']:.0f} steps/s "
              f"(x{b['ratio_batch_vs_single']:.2f}, {same})")
    if args.scaling:
        for kind in ("rays", "obstacles"):
            for case in result["scaling"][kind]:
                print(f"  {case['rays']:>4} rays {case['obstacles']:>5} obstacles: floor "
                      f"{case['floor_steps_per_second']:>7.0f} steps/s, full "
                      f"{case['full_steps_per_second']:>7.0f} ({case['ratio_full_vs_floor']:.2f}),"
                      f" controller {case['controller_us_per_update']:.0f} us/update, peak "
                      f"{case['peak_rss_mb']:.0f} MB")
        long = result["scaling"]["long_run"]
        print(f"  long recorded run {long['sim_time']:.0f} s: resident memory "
              f"{long['rss_mb_first_tenth']:.0f} MB in the first tenth, "
              f"{long['rss_mb_last_tenth']:.0f} MB in the last, max {long['rss_mb_max']:.0f} MB;"
              f" recording {long['recording_mb']:.0f} MB")
    return 0
