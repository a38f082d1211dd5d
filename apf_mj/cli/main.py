"""The ``apf-mj`` command line.

Exit codes: 0 the goal was reached; 1 the run ended otherwise (collision, timeout, stuck,
diverged); 2 bad input (a one-line ``apf-mj: error: ...`` on stderr, no traceback); 130 when
interrupted with Ctrl-C, 143 with SIGTERM (the recording is finished properly either way).

Recording (foxglove-sdk) and reading recordings (mcap) are imported only by the commands that
use them, so ``apf-mj run --no-record`` starts quickly.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from apf_mj._version import __version__
from apf_mj.errors import ApfMjError, InputError, ParameterError
from apf_mj.model.resources import builtin_worlds, default_robot, file_or_shipped, models_dir
from apf_mj.model.world import Pose2D, load_scenario
from apf_mj.nav.drive import HeadingParams
from apf_mj.nav.escape import EscapeParams
from apf_mj.nav.fields import ApfParams
from apf_mj.nav.methods import METHOD_NAMES, Settings, controller_for
from apf_mj.nav.params import field_names
from apf_mj.sim.loop import PERCEPTIONS, Observer, Outcome, RunConfig, Status, run

EXIT_REACHED = 0
EXIT_NOT_REACHED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143

DEFAULT_WORLD = "clutter"
DEFAULT_LOGS = Path("logs")


class UsageError(InputError):
    """A command-line option that argparse rejected."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def _floats(text: str, count: int, option: str, names: str) -> tuple[float, ...]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{option} takes {names} as {count} finite numbers, "
                                         f"got {text!r}")
    return values


def _start(text: str) -> Pose2D:
    x, y, yaw = _floats(text, 3, "--start", "X,Y,YAW [m, m, rad]")
    return Pose2D(x, y, yaw)


def _goal(text: str) -> tuple[float, float]:
    x, y = _floats(text, 2, "--goal", "X,Y [m]")
    return (x, y)


def _number(text: str, zero_ok: bool) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and (value >= 0 if zero_ok else value > 0)):
        bound = ">= 0" if zero_ok else "> 0"
        raise argparse.ArgumentTypeError(f"expected a finite number {bound}, got {text!r}")
    return value


def _positive(text: str) -> float:
    return _number(text, zero_ok=False)


def _non_negative(text: str) -> float:
    return _number(text, zero_ok=True)


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number, got {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port from 0 to 65535, got {text!r}")
    return value


def _method(text: str) -> str:
    if text not in METHOD_NAMES:
        raise argparse.ArgumentTypeError(
            f"unknown method {text!r}; known: {', '.join(METHOD_NAMES)}")
    return text


def _methods(text: str) -> list[str]:
    names = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in names if m not in METHOD_NAMES]
    if not names or unknown:
        raise argparse.ArgumentTypeError(
            f"unknown method {unknown[0]!r}; known: {', '.join(METHOD_NAMES)}" if unknown
            else "expected a comma-separated list of methods")
    return list(dict.fromkeys(names))


def _selection(text: str) -> list[int]:
    from apf_mj.bench.barn import parse_selection

    try:
        return parse_selection(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1, got {value}")
    return value


def _assignment(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return name.strip(), value.strip()


def resolve_world(text: str) -> Path:
    """A world path, or the shipped world of that name (``clutter``, ``empty``, ...)."""
    if Path(text).is_dir():
        raise InputError(f"world file {text}: is a folder")
    return file_or_shipped(text, builtin_worlds(), "world file", "built-in world")


def _add_settings_options(parser: argparse.ArgumentParser) -> None:
    """``--set`` and ``--profile``, the same on every command that builds a controller."""
    parser.add_argument("--set", dest="overrides", type=_assignment, action="append",
                        default=[], metavar="NAME=VALUE",
                        help="set a parameter, e.g. --set eta=1.5 (repeatable)")
    parser.add_argument("--profile", default=None, metavar="NAME_OR_FILE",
                        help="start from a settings profile: a shipped one by name (e.g. barn) "
                             "or a TOML file; --set applies on top")


def build_parser() -> argparse.ArgumentParser:
    """The ``apf-mj`` parser with every command and option."""
    parser = _Parser(
        prog="apf-mj",
        description="A differential-drive robot in MuJoCo, steered by an artificial potential "
                    "field toward a goal among obstacles it senses with rangefinders.",
    )
    parser.add_argument("--version", action="version", version=f"apf-mj {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    params = ", ".join(f"{f}={getattr(ApfParams(), f):g}" for f in ApfParams.names())
    escape = ", ".join(f"{f}={getattr(EscapeParams(), f):g}" for f in field_names(EscapeParams()))
    heading = ", ".join(f"{f}={getattr(HeadingParams(), f):g}"
                        for f in field_names(HeadingParams()))
    run_parser = commands.add_parser(
        "run", help="run one scenario headless and print its outcome",
        description="Run one scenario headless: load the world, attach the robot at the start, "
                    "close the loop until the goal is reached or the run ends otherwise.",
        epilog=f"Field parameters (--set) and their defaults, from the paper: {params}. "
               f"Escape-method parameters: {escape}. Heading control: {heading}. "
               "Body: circle_fraction=1 (0: the robot's circle is its half width). "
               "Exit codes: 0 reached, 1 other end, 2 bad input, 130 interrupted (Ctrl-C), "
               "143 terminated (SIGTERM).",
    )
    run_parser.add_argument(
        "--world", default=DEFAULT_WORLD, metavar="PATH",
        help=f"world MJCF file, or a built-in world's name "
             f"({', '.join(builtin_worlds())}; default: {DEFAULT_WORLD})")
    run_parser.add_argument("--robot", type=Path, default=None, metavar="PATH",
                            help="robot MJCF file (default: models/diffbot/diffbot.xml)")
    run_parser.add_argument("--method", type=_method, default="modified", metavar="NAME",
                            help=f"method: {', '.join(METHOD_NAMES)} (default: modified)")
    run_parser.add_argument("--perception", default="rangefinder", metavar="MODE",
                            help=f"{' or '.join(PERCEPTIONS)}: the robot's rays, or the exact "
                                 "geometry for comparison (default: rangefinder)")
    _add_settings_options(run_parser)
    run_parser.add_argument("--start", type=_start, default=None, metavar="X,Y,YAW",
                            help="start pose [m, m, rad]; overrides the world's start site")
    run_parser.add_argument("--goal", type=_goal, default=None, metavar="X,Y",
                            help="goal position [m]; overrides the world's goal site")
    defaults = RunConfig()
    run_parser.add_argument("--time-limit", type=_positive, default=defaults.time_limit,
                            metavar="S", help=f"simulated-time limit [s] "
                                              f"(default: {defaults.time_limit:g})")
    run_parser.add_argument("--control-rate", type=_positive,
                            default=1.0 / defaults.control_period, metavar="HZ",
                            help=f"controller updates per second of simulated time "
                                 f"(default: {1.0 / defaults.control_period:g})")
    run_parser.add_argument("--goal-tolerance", type=_positive,
                            default=defaults.goal_tolerance, metavar="M",
                            help=f"distance to the goal that counts as reached [m] "
                                 f"(default: {defaults.goal_tolerance:g})")
    run_parser.add_argument("--json", action="store_true",
                            help="print the outcome as one JSON object")
    record = run_parser.add_argument_group("recording and live view")
    record.add_argument("--out", type=Path, default=None, metavar="PATH",
                        help="MCAP file to record to (default: "
                             "logs/<UTC time>_<world>_<method>.mcap)")
    record.add_argument("--no-record", action="store_true", help="do not record")
    record.add_argument("--live", action="store_true",
                        help="also serve the run live over Foxglove's WebSocket protocol")
    record.add_argument("--live-host", default="127.0.0.1", metavar="HOST",
                        help="address the live server listens on (default: 127.0.0.1)")
    record.add_argument("--live-port", type=_port, default=8765, metavar="PORT",
                        help="port of the live server (default: 8765; 0 picks a free one)")
    record.add_argument("--live-speed", type=_non_negative, default=1.0, metavar="X",
                        help="pace a live run at X times real time; 0 runs unpaced "
                             "(default: 1)")

    info_parser = commands.add_parser(
        "info", help="summarise a recording: duration, topics, scenario, outcome",
        description="Summarise an MCAP recording. A torn file (the run was killed) is "
                    "salvaged chunk by chunk and the summary says so.")
    info_parser.add_argument("file", type=Path, metavar="FILE.mcap")
    info_parser.add_argument("--json", action="store_true", help="print one JSON object")

    bench_parser = commands.add_parser(
        "bench", help="run every world x method in parallel, score the runs, write a report",
        description="Run every world of the suites with every method, in parallel over "
                    "processes; score each run against the known world; write runs.csv, "
                    "runs.json, report.md and pictures (with the plot extra).")
    bench_parser.add_argument("target", nargs="*", metavar="barn DIR",
                              help="'barn DIR' runs the BARN worlds in DIR with the challenge's "
                                   "protocol instead of suites")
    bench_parser.add_argument("--worlds", type=_selection, default=None, metavar="I,J,K",
                              help="with barn: only these world indices (e.g. 0,6,12 or 1-49)")
    bench_parser.add_argument("--suite", action="append", default=None, metavar="NAME_OR_FOLDER",
                              help="a suite (all, basic, paper, traps), a folder of worlds or a "
                                   "world file; repeatable (default: all)")
    bench_parser.add_argument("--methods", type=_methods, default=None,
                              metavar="M1,M2", help=f"comma-separated methods (default: "
                                                    f"{','.join(METHOD_NAMES)}; escape with barn)")
    bench_parser.add_argument("--jobs", type=_jobs, default=None, metavar="N",
                              help="worker processes (default: the number of cores)")
    bench_parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                              help="output folder (default: logs/bench-<UTC time>)")
    bench_parser.add_argument("--robot", type=Path, default=None, metavar="PATH",
                              help="robot MJCF file (default: models/diffbot/diffbot.xml; "
                                   "models/jackal/jackal.xml with barn)")
    _add_settings_options(bench_parser)
    bench_parser.add_argument("--time-limit", type=_positive, default=defaults.time_limit,
                              metavar="S", help=f"simulated-time limit per run [s] "
                                                f"(default: {defaults.time_limit:g})")
    bench_parser.add_argument("--sense-every-step", action="store_true",
                              help="evaluate the sensors at every physics step, as MuJoCo does "
                                   "by default, instead of only before each controller update "
                                   "(the same results, slower: for checking that)")
    bench_parser.add_argument("--no-plots", action="store_true",
                              help="skip the pictures even if matplotlib is installed")
    bench_parser.add_argument("--json", action="store_true",
                              help="print the summary and every run as one JSON object")

    sweep_parser = commands.add_parser(
        "sweep", help="sweep parameter values x method x world, locally or on Ray",
        description="Run every combination of --grid values x method x world (x seed), each "
                    "as in apf-mj bench, on this machine's process pool or as Ray tasks. "
                    "Records are appended to runs.jsonl as they finish, so --resume DIR "
                    "finishes an interrupted sweep; the output folder gets runs.csv, "
                    "runs.json, report.md with a table per parameter pair, and a heat map per "
                    "pair (plot extra).")
    sweep_parser.add_argument("--suite", action="append", default=None,
                              metavar="NAME_OR_FOLDER",
                              help="a suite (all, basic, paper, traps), a folder of worlds or a "
                                   "world file; repeatable (default: all)")
    sweep_parser.add_argument("--methods", type=_methods, default=None, metavar="M1,M2",
                              help=f"comma-separated methods (default: {','.join(METHOD_NAMES)})")
    sweep_parser.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2",
                              help="a parameter and its values, e.g. --grid eta=1,2,4 "
                                   "(repeatable; every combination is run)")
    sweep_parser.add_argument("--seeds", type=_jobs, default=1, metavar="N",
                              help="runs per combination, each from a start offset by its seed "
                                   "(seed 0: the world's start; default: 1)")
    sweep_parser.add_argument("--jobs", type=_jobs, default=None, metavar="N",
                              help="worker processes, or CPUs of a local Ray instance "
                                   "(default: the number of cores)")
    sweep_parser.add_argument("--batch", type=_jobs, default=1, metavar="N",
                              help="step up to N runs of a field method (classic, modified) "
                                   "together in one worker, with one vectorised controller; "
                                   "the same records, less Python per run (default: 1)")
    sweep_parser.add_argument("--executor", choices=("local", "ray"), default="local",
                              help="local process pool (default) or Ray tasks (the ray extra)")
    sweep_parser.add_argument("--address", default=None, metavar="ADDR",
                              help="with --executor ray: the cluster to join (auto, HOST:PORT, "
                                   "ray://HOST:PORT); without it a local instance is started")
    sweep_parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                              help="output folder (default: logs/sweep-<UTC time>)")
    sweep_parser.add_argument("--resume", type=Path, default=None, metavar="DIR",
                              help="finish the sweep in DIR: run only what its runs.jsonl "
                                   "does not hold")
    sweep_parser.add_argument("--robot", type=Path, default=None, metavar="PATH",
                              help="robot MJCF file (default: models/diffbot/diffbot.xml)")
    _add_settings_options(sweep_parser)
    sweep_parser.add_argument("--time-limit", type=_positive, default=defaults.time_limit,
                              metavar="S", help=f"simulated-time limit per run [s] "
                                                f"(default: {defaults.time_limit:g})")
    sweep_parser.add_argument("--record", action="store_true",
                              help="record every run to its own MCAP file under DIR/recordings")
    sweep_parser.add_argument("--no-plots", action="store_true",
                              help="skip the heat maps even if matplotlib is installed")
    sweep_parser.add_argument("--json", action="store_true",
                              help="print the summary and the pair tables as one JSON object")

    world_parser = commands.add_parser("world", help="make worlds: random layouts",
                                       description="Make world files.")
    world_commands = world_parser.add_subparsers(dest="world_command", required=True,
                                                 metavar="WORLD_COMMAND")
    random_parser = world_commands.add_parser(
        "random", help="random boxes and cylinders with a guaranteed free path",
        description="Write a random world of boxes and cylinders with a guaranteed free path "
                    "from start to goal for a disc of --clearance radius. The same seed gives "
                    "the same world.")
    random_parser.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    random_parser.add_argument("--density", type=_non_negative, default=0.1, metavar="X",
                               help="fraction of the floor covered by obstacles, 0 to 0.5 "
                                    "(default: 0.1)")
    random_parser.add_argument("--size", type=_positive, default=20.0, metavar="M",
                               help="side of the square world [m] (default: 20)")
    random_parser.add_argument("--clearance", type=_positive, default=0.25, metavar="M",
                               help="radius of the disc the free path is guaranteed for [m] "
                                    "(default: 0.25)")
    random_parser.add_argument("--count", type=_jobs, default=None, metavar="N",
                               help="write N worlds (seeds S, S+1, ...) into the folder -o")
    random_parser.add_argument("-o", "--out", type=Path, required=True, metavar="FILE",
                               help="world file to write (a folder with --count)")

    sdf_parser = world_commands.add_parser(
        "import-sdf", help="convert a Gazebo SDF world's static boxes and cylinders",
        description="Convert the static models of a Gazebo SDF world with box, cylinder or "
                    "sphere collisions into an apf-mj world MJCF. Everything else is reported "
                    "by name and left out.")
    sdf_parser.add_argument("source", type=Path, metavar="FILE.world")
    sdf_parser.add_argument("-o", "--out", type=Path, required=True, metavar="OUT.xml")
    sdf_parser.add_argument("--start", type=_start, default=None, metavar="X,Y,YAW",
                            help="start pose [m, m, rad] for the world's start site")
    sdf_parser.add_argument("--goal", type=_goal, default=None, metavar="X,Y",
                            help="goal [m] for the world's goal site")

    perf_parser = commands.add_parser(
        "perf", help="measure how close a run comes to the cost of its physics",
        description="Measure, in one process on one compiled world and robot, the physics "
                    "floor (sensors only at the control rate, constant commands), the naive "
                    "case (every sensor every step), and the full loop without and with "
                    "recording; print steps per second, real-time factors and ratios. A "
                    "benchmark: its numbers depend on the machine.")
    perf_parser.add_argument("--world", default=DEFAULT_WORLD, metavar="PATH",
                             help=f"world file or built-in name (default: {DEFAULT_WORLD})")
    perf_parser.add_argument("--robot", type=Path, default=None, metavar="PATH",
                             help="robot MJCF file (default: models/diffbot/diffbot.xml)")
    perf_parser.add_argument("--method", type=_method, default="modified", metavar="NAME",
                             help="method of the full loop (default: modified)")
    perf_parser.add_argument("--duration", type=_positive, default=20.0, metavar="S",
                             help="simulated time per repeat [s] (default: 20)")
    perf_parser.add_argument("--repeats", type=_jobs, default=3, metavar="N",
                             help="repeats per case; the median is kept (default: 3)")
    perf_parser.add_argument("--batch", type=_jobs, default=0, metavar="N",
                             help="also run N runs (eta 1..4) one by one and batched, and "
                                  "compare their throughput (field methods only)")
    perf_parser.add_argument("--scaling", action="store_true",
                             help="also measure cost and peak memory with 36/180/360 rays and "
                                  "10/100/1000 obstacles, and memory over a long recorded run")
    perf_parser.add_argument("--long", type=_positive, default=1800.0, metavar="S",
                             help="simulated length of the long run of --scaling [s] "
                                  "(default: 1800)")
    _add_settings_options(perf_parser)
    perf_parser.add_argument("--json", action="store_true", help="print one JSON object")

    recover_parser = commands.add_parser(
        "recover", help="rewrite what a torn recording holds as a valid, indexed file",
        description="Salvage every complete chunk of a (torn) MCAP recording and write it as "
                    "a valid, indexed MCAP file.")
    recover_parser.add_argument("source", type=Path, metavar="IN")
    recover_parser.add_argument("target", type=Path, metavar="OUT")
    return parser


def _summary(outcome: Outcome, rate: float, recording: Path | None) -> str:
    clearance = "     n/a   (no obstacles)" if outcome.min_clearance is None else (
        f"{outcome.min_clearance:8.3f} m")
    head = f"{outcome.status}: {outcome.world} with the {outcome.method} field " \
           f"({outcome.perception})"
    if outcome.detail:
        head += f" - {outcome.detail}"
    return "\n".join([
        head,
        f"  sim time        {outcome.sim_time:8.2f} s   "
        f"{outcome.iterations} controller updates at {rate:g} Hz",
        f"  path length     {outcome.path_length:8.2f} m",
        f"  min clearance   {clearance}",
        f"  final distance  {outcome.final_distance:8.3f} m",
        f"  wall time       {outcome.wall_time:8.2f} s   "
        f"{outcome.realtime_factor:.0f}x real time",
        f"  recording       {recording if recording is not None else 'off'}",
    ])


def _run(args: argparse.Namespace) -> int:
    settings = _settings(args)
    params = settings.apf
    if args.perception not in PERCEPTIONS:
        raise InputError(f"--perception: unknown mode {args.perception!r}; "
                         f"known: {', '.join(PERCEPTIONS)}")
    config = RunConfig(
        control_period=1.0 / args.control_rate,
        time_limit=args.time_limit,
        goal_tolerance=args.goal_tolerance,
        perception=args.perception,
    )
    world = resolve_world(args.world)
    robot = args.robot if args.robot is not None else default_robot()
    scenario = load_scenario(world, robot, start=args.start, goal=args.goal)
    robot_parts = scenario.robot
    controller = controller_for(robot_parts, args.method, settings)
    observers, recording = _observers(args, scenario)
    with _signals_end_the_run() as stop:
        outcome = run(scenario, controller, config, observers, stop)
    if args.json:
        record = outcome.to_dict()
        record.update(recording=str(recording) if recording is not None else None,
                      world_file=str(world), robot_file=str(robot),
                      params={f: getattr(params, f) for f in ApfParams.names()},
                      settings=settings.values(),
                      start=[scenario.start.x, scenario.start.y, scenario.start.yaw],
                      goal=scenario.goal.tolist())
        print(json.dumps(record))
    else:
        rate = 1.0 / (config.steps_per_update(scenario.model.opt.timestep)
                      * scenario.model.opt.timestep)
        print(_summary(outcome, rate, recording))
    if outcome.status == Status.INTERRUPTED.value:
        return EXIT_TERMINATED if outcome.detail == "SIGTERM" else EXIT_INTERRUPTED
    return EXIT_REACHED if outcome.reached else EXIT_NOT_REACHED


def _observers(args: argparse.Namespace, scenario) -> tuple[list[Observer], Path | None]:
    """Publisher, recording and live server as the options ask; files and ports opened now."""
    if args.no_record and not args.live:
        return [], None
    import foxglove

    from apf_mj.record.topics import Publisher

    context = foxglove.Context()
    observers: list[Observer] = [Publisher(context)]
    recording = None
    if not args.no_record:
        from apf_mj.record.writer import McapRecording, default_path

        if args.out is not None:
            path, option = args.out, "--out"
        else:
            try:
                DEFAULT_LOGS.mkdir(exist_ok=True)
            except OSError as exc:
                raise InputError(f"logs folder {DEFAULT_LOGS.resolve()}: cannot be created "
                                 f"({exc.strerror}); use --out or --no-record") from None
            path = default_path(DEFAULT_LOGS, scenario.name, args.method)
            option = "recording"
        recorder = McapRecording(path, context, option)
        observers.append(recorder)
        recording = recorder.path
    if args.live:
        from apf_mj.record.live import LiveServer

        server = LiveServer(context, args.live_host, args.live_port, args.live_speed)
        observers.append(server)
        print(f"apf-mj: serving live on ws://{args.live_host}:{server.port} "
              "(Foxglove: Open connection > Foxglove WebSocket)", file=sys.stderr)
    return observers, recording


@contextmanager
def _signals_end_the_run() -> Iterator[Callable[[], str | None]]:
    """While a run goes, SIGINT and SIGTERM ask it to stop after the current update.

    Yields:
        The poll the run loop asks: the name of the signal received, or None.
    """
    received: list[str] = []

    def note(signum: int, frame: object) -> None:
        received.append(signal.Signals(signum).name)

    previous = {s: signal.signal(s, note) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield lambda: received[0] if received else None
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _info(args: argparse.Namespace) -> int:
    from apf_mj.record.reader import read_info

    info = read_info(args.file)
    if args.json:
        print(json.dumps(info.to_dict()))
        return 0
    state = "complete" if info.complete else (
        f"TORN: salvaged {info.salvaged_chunks} complete chunks ({info.reason})")
    lines = [f"{info.path}: {state}",
             f"  duration  {info.duration:.2f} s ({info.start:.3f} to {info.end:.3f} s sim time)",
             "  topics"]
    for t in info.topics:
        rate = (f"{(t.count - 1) / info.duration:7.1f} Hz" if info.duration > 0 and t.count > 1
                else "       -")
        lines.append(f"    {t.topic:<18} {t.schema:<26} {t.count:7d} msgs {rate}")
    sc = info.scenario
    if sc:
        lines.append(f"  scenario  world {sc.get('world')} ({sc.get('world_file')}), method "
                     f"{sc.get('method')}, perception {sc.get('perception')}")
        lines.append(f"            start {sc.get('start')}, goal {sc.get('goal')}, "
                     f"params {sc.get('params')}")
        lines.append(f"            apf-mj {sc.get('apf_mj_version')}, "
                     f"mujoco {sc.get('mujoco_version')}")
    else:
        lines.append("  scenario  none recorded")
    oc = info.outcome
    if oc:
        lines.append(f"  outcome   {oc.get('status')} after {oc.get('sim_time', 0):.2f} s, "
                     f"{oc.get('iterations')} updates, path {oc.get('path_length', 0):.2f} m, "
                     f"final distance {oc.get('final_distance', 0):.3f} m")
    else:
        lines.append("  outcome   none recorded (the run did not finish the file)")
    print("\n".join(lines))
    return 0


def _settings(args: argparse.Namespace) -> Settings:
    """The settings of ``--profile`` with ``--set`` on top."""
    from apf_mj.profiles import load_profile

    settings = Settings()
    if args.profile:
        settings = load_profile(args.profile, settings)
    try:
        return settings.with_values(dict(args.overrides))
    except ParameterError as exc:
        raise ParameterError(f"--set: {exc}") from None


def _output_folder(out: Path | None, default_name: str) -> Path:
    """An output folder that does not exist yet, made now; ``logs/<default_name>`` if none."""
    import datetime as dt

    if out is None:
        stamp = f"{dt.datetime.now(dt.UTC):%Y%m%dT%H%M%SZ}"
        out = DEFAULT_LOGS / f"{default_name}-{stamp}"
        out.parent.mkdir(exist_ok=True)
    if not out.parent.is_dir():
        raise InputError(f"--out {out}: folder {out.parent} does not exist")
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file")
    if out.is_dir() and any(out.iterdir()):
        raise InputError(f"--out {out}: folder is not empty")
    try:
        out.mkdir(exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {out}: cannot be created ({exc.strerror})") from None
    return out


def _bench(args: argparse.Namespace) -> int:
    import os
    import time

    import mujoco

    from apf_mj.bench import plots, report
    from apf_mj.bench import suite as bench

    settings = _settings(args)
    barn = bool(args.target)
    if barn and (len(args.target) != 2 or args.target[0] != "barn"):
        raise InputError(f"bench: expected 'barn DIR', got {' '.join(args.target)!r}")
    if barn and args.suite:
        raise InputError("bench barn: --suite does not go with barn DIR")
    if not barn and args.worlds is not None:
        raise InputError("bench: --worlds goes with barn DIR")
    methods = args.methods or (["escape"] if barn else list(METHOD_NAMES))
    robot = args.robot if args.robot is not None else (
        models_dir() / "jackal" / "jackal.xml" if barn else default_robot())
    workers = args.jobs or os.cpu_count() or 1
    values = tuple(settings.values().items())
    if barn:
        from apf_mj.bench import barn as protocol

        folder = Path(args.target[1])
        worlds = protocol.find_worlds(folder, args.worlds)
        times = {i: protocol.load_optimal_time(folder, i) for i, _ in worlds}
        out = _output_folder(args.out, "bench-barn")
        converted = _convert_barn(worlds, out / "worlds")
        config = RunConfig(time_limit=protocol.TIME_LIMIT, goal_tolerance=protocol.SUCCESS_RADIUS,
                           stuck_window=2 * protocol.TIME_LIMIT,
                           sense_every_step=args.sense_every_step)
        load_scenario(converted[0][1], robot)  # the robot loads, before any run starts
        jobs = [bench.Job(path, robot, method, values, config, f"world_{i}", times[i])
                for i, path in converted for method in methods]
        costs = None
        title = f"BARN {folder}"
    else:
        worlds_list = bench.resolve_suites(args.suite or ["all"])
        # Every world loads before any run starts.
        loaded = {world: load_scenario(world, robot) for world in worlds_list}
        out = _output_folder(args.out, "bench")
        config = RunConfig(time_limit=args.time_limit, sense_every_step=args.sense_every_step)
        jobs = [bench.Job(world, robot, method, values, config)
                for world in worlds_list for method in methods]
        costs = [bench.job_cost(loaded[job.world], job.method) for job in jobs]
        title = ", ".join(args.suite or ["all"])
    started = time.perf_counter()
    records = bench.run_jobs(jobs, workers, progress=sys.stderr.isatty(), costs=costs)
    wall = time.perf_counter() - started
    summary = bench.summarise(records, methods)
    meta = {
        "title": title,
        "command": "apf-mj " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["bench"]
        else "apf-mj bench",
        "worlds": len(jobs) // len(methods), "jobs": workers, "wall_time": wall,
        "apf_mj_version": __version__, "mujoco_version": mujoco.__version__,
        "robot": str(robot), "methods": methods, "settings": settings.values(),
        "profile": args.profile,
    }
    if barn:
        meta["barn"] = report.barn_summary(records, methods)
    pictures: dict[str, str] = {}
    if not args.no_plots and plots.available():
        plots.plot_summary(summary, methods, out / "summary.png", title)
        pictures["summary"] = "summary.png"
        shown = report.barn_picks(records) if barn else None
        for world in dict.fromkeys(job.world for job in jobs):
            mine = [r for r in records if r["world_file"] == str(world)]
            if shown is not None and mine[0]["world"] not in shown:
                continue
            scenario = load_scenario(world, robot)
            name = f"world_{scenario.name}.png".replace("world_world_", "world_")
            plots.plot_world(scenario, mine, out / name, mine[0]["world"])
            pictures[mine[0]["world"]] = name
    report.write_tables(out, records, summary, meta,
                        bench.RUN_FIELDS + (["optimal_time", "score"] if barn else []))
    (out / "report.md").write_text(report.markdown(records, summary, meta, methods, pictures))
    if args.json:
        print(json.dumps({"out": str(out), "meta": meta, "summary": summary,
                          "runs": [{k: v for k, v in r.items() if k != "trail"}
                                   for r in records]}))
        return 0
    print(f"{len(records)} runs in {wall:.1f} s with {workers} jobs -> {out}/report.md")
    if barn:
        for method, parts in meta["barn"].items():
            for part, b in parts.items():
                if b["worlds"]:
                    print(f"  {method:<9} {part:<9} {b['worlds']:>4} worlds  success "
                          f"{b['success']:.3f}  collision {b['collision']:.3f}  timeout "
                          f"{b['timeout']:.3f}  mean time {_fmt_opt(b['mean_time'])} s  "
                          f"score {b['score']:.4f}")
        return 0
    print(f"  {'method':<10} {'reached':>9} {'collisions':>10} {'stuck':>6} {'timeouts':>8} "
          f"{'median path ratio':>18}")
    for method in methods:
        s = summary[method]
        ratio = s["median_path_ratio"]
        print(f"  {method:<10} {s['reached']:>4}/{s['runs']:<4} {s['collisions']:>10} "
              f"{s['stuck']:>6} {s['timeouts']:>8} "
              f"{'-' if ratio is None else f'{ratio:.2f}':>18}")
    return 0


def _fmt_opt(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def _convert_barn(worlds: list[tuple[int, Path]], folder: Path) -> list[tuple[int, Path]]:
    """SDF -> MJCF for every BARN world, with the protocol's start and goal."""
    from apf_mj.bench import barn as protocol
    from apf_mj.model.sdf import convert

    folder.mkdir()
    converted = []
    for index, source in worlds:
        target = folder / f"world_{index}.xml"
        conversion = convert(source, target, protocol.START, protocol.GOAL)
        if conversion.skipped:
            print(f"apf-mj: {source}: left out {len(conversion.skipped)} element(s), e.g. "
                  f"{conversion.skipped[0]}", file=sys.stderr)
        converted.append((index, target))
    return converted


def _world(args: argparse.Namespace) -> int:
    if args.world_command == "import-sdf":
        return _import_sdf(args)
    from apf_mj.model.generators import RandomWorldParams, write_world

    params = RandomWorldParams(size=args.size, density=args.density, clearance=args.clearance)
    out: Path = args.out
    if args.count is None:
        if out.is_dir():
            raise InputError(f"-o {out}: is a folder (give a file, or use --count)")
        if not out.parent.is_dir():
            raise InputError(f"-o {out}: folder {out.parent} does not exist")
        length = write_world(out, args.seed, params)
        print(f"{out}: seed {args.seed}, density {args.density:g}, free path {length:.2f} m")
        return 0
    if out.exists() and not out.is_dir():
        raise InputError(f"-o {out}: is a file (--count writes a folder)")
    if not out.parent.is_dir():
        raise InputError(f"-o {out}: folder {out.parent} does not exist")
    out.mkdir(exist_ok=True)
    digits = len(str(args.seed + args.count - 1))
    for seed in range(args.seed, args.seed + args.count):
        write_world(out / f"random_{seed:0{digits}d}.xml", seed, params)
    print(f"{out}: {args.count} worlds, seeds {args.seed}..{args.seed + args.count - 1}, "
          f"density {args.density:g}")
    return 0


def _import_sdf(args: argparse.Namespace) -> int:
    from apf_mj.model.sdf import convert

    start = None if args.start is None else (args.start.x, args.start.y, args.start.yaw)
    conversion = convert(args.source, args.out, start, args.goal)
    print(f"{args.out}: {len(conversion.shapes)} obstacles from {args.source}"
          + ("" if conversion.floor else " (no ground plane found; a floor was added)"))
    for line in conversion.skipped:
        print(f"  left out: {line}")
    if start is None or args.goal is None:
        print("  note: no --start/--goal given; give them to apf-mj run or add the sites")
    return 0


def _perf(args: argparse.Namespace) -> int:
    from apf_mj.bench.perf import measure, measure_batch, scaling

    settings = _settings(args)
    robot = args.robot if args.robot is not None else default_robot()
    world = resolve_world(args.world)
    if args.batch and args.method == "escape":
        raise InputError("--batch: method escape cannot run batched; use --method modified "
                         "or classic")
    scenario = load_scenario(world, robot)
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
             "full": "full loop", "full_recording": "full loop + recording"}
    for key, label in names.items():
        case = result[key]
        print(f"  {label:<28} {case['steps_per_second']:>9.0f} steps/s "
              f"{case['realtime_factor']:>7.1f}x real time")
    print(f"  full / floor {result['ratio_full_vs_floor']:.2f}, full + recording / floor "
          f"{result['ratio_full_recording_vs_floor']:.2f}, full / naive "
          f"{result['ratio_full_vs_naive']:.2f}")
    print(f"  per controller update, above the floor: {result['controller_us_per_update']:.0f} us"
          f" = perception {result['perception_us_per_update']:.0f} + field and drive "
          f"{result['field_drive_us_per_update']:.0f} + the rest of the loop "
          f"{result['loop_us_per_update']:.0f}; recording {result['recording_us_per_update']:.0f}"
          " us more")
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


def _sweep_plan(args: argparse.Namespace):
    from apf_mj.bench import suite as bench
    from apf_mj.bench.sweep import Grid, Plan

    grid = Grid.parse(args.grid)
    robot = (args.robot if args.robot is not None else default_robot()).resolve()
    worlds = tuple(w.resolve() for w in bench.resolve_suites(args.suite or ["all"]))
    # Planning the runs loads every world, so a bad one stops the sweep before any run.
    return Plan(worlds, robot, tuple(args.methods or METHOD_NAMES), grid, args.seeds,
                tuple(_settings(args).values().items()), args.time_limit, args.record)


def _sweep(args: argparse.Namespace) -> int:
    import time

    import mujoco

    from apf_mj.bench import sweep

    if args.address is not None and args.executor != "ray":
        raise InputError("--address goes with --executor ray")
    if args.executor == "ray":
        sweep.check_ray(args.address)  # before any output folder is made
    if args.resume is not None:
        out = args.resume
        plan_file = out / sweep.PLAN_FILE
        if not plan_file.is_file():
            raise InputError(f"--resume {out}: no sweep there (no {sweep.PLAN_FILE})")
        if args.out is not None and args.out.resolve() != out.resolve():
            raise InputError(f"--resume {out} and --out {args.out} name different folders")
        try:
            plan = sweep.Plan.from_dict(json.loads(plan_file.read_text()))
        except (ValueError, KeyError, TypeError) as exc:
            raise InputError(f"{plan_file}: not a sweep plan ({exc})") from None
        if args.grid and [r.run_id for r in _sweep_plan(args).runs(out)] != \
                [r.run_id for r in plan.runs(out)]:
            raise InputError(f"--resume {out}: the sweep given differs from the one there; "
                             "give --resume DIR alone to finish it")
    else:
        plan = _sweep_plan(args)
        out = _output_folder(args.out, "sweep")
        (out / sweep.PLAN_FILE).write_text(json.dumps(plan.to_dict(), indent=1))
    runs = plan.runs(out)
    log = sweep.ResultLog(out / sweep.LOG_FILE)
    done, todo = sweep.pending(runs, log)
    log.rewrite(done)
    workers = args.jobs or os.cpu_count() or 1
    if not args.json:
        combos = len(plan.grid.points())
        print(f"sweep: {combos} parameter sets x {len(plan.methods)} methods x "
              f"{len(plan.worlds)} worlds x {plan.seeds} seeds = {len(runs)} runs; "
              f"{len(done)} done, {len(todo)} to run on {args.executor} ({workers} workers)",
              flush=True)
    started = time.perf_counter()
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        executed = sweep.execute(runs, todo, log, args.executor, workers, args.address,
                                 progress=sys.stderr.isatty(), batch=args.batch)
    except KeyboardInterrupt as exc:
        finished = len(log.read())
        print(f"apf-mj: sweep interrupted: {finished} of {len(runs)} runs are in {log.path}; "
              f"finish with: apf-mj sweep --resume {out}", file=sys.stderr)
        return EXIT_TERMINATED if str(exc) == "SIGTERM" else EXIT_INTERRUPTED
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    wall = time.perf_counter() - started
    records = sweep.ordered(runs, log.read())
    meta = {
        "kind": "sweep", "title": ", ".join(f"{k}={','.join(f'{v:g}' for v in vs)}"
                                            for k, vs in plan.grid.axes),
        "shape": f"{len(plan.grid.points())} parameter sets x {len(plan.methods)} methods x "
                 f"{len(plan.worlds)} worlds x {plan.seeds} seeds",
        "command": "apf-mj " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["sweep"]
        else "apf-mj sweep",
        "worlds": len(plan.worlds), "jobs": workers, "executor": args.executor,
        "batch": args.batch,
        "address": args.address, "wall_time": wall, "runs_this_time": executed,
        "apf_mj_version": __version__, "mujoco_version": mujoco.__version__,
        "robot": str(plan.robot), "methods": list(plan.methods), "plan": plan.to_dict(),
    }
    result = sweep.write_outputs(out, plan, records, meta, not args.no_plots)
    if args.json:
        print(json.dumps({"out": str(out), "meta": meta, **result}))
        return 0
    print(f"{len(records)} runs ({executed} this time, {wall:.1f} s) -> {out}/report.md")
    for line in sweep.tables_markdown(result["pairs"])[4:]:
        print(f"  {line}" if line else "")
    return 0


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _recover(args: argparse.Namespace) -> int:
    from apf_mj.record.reader import recover

    found = recover(args.source, args.target)
    state = "was complete" if found.complete else (
        f"was torn; salvaged {found.chunks} complete chunks")
    print(f"{args.target}: {len(found.messages)} messages on {len(found.channels)} topics "
          f"({args.source} {state})")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default: ``sys.argv[1:]``); return the exit code."""
    try:
        args = build_parser().parse_args(argv)
        command = {"run": _run, "info": _info, "recover": _recover, "bench": _bench,
                   "world": _world, "perf": _perf, "sweep": _sweep}[args.command]
        return command(args)
    except ApfMjError as exc:
        print(f"apf-mj: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("apf-mj: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
