"""The ``apf-mj`` command line.

Exit codes: 0 the goal was reached; 1 the run ended otherwise (collision, timeout, stuck,
diverged); 2 bad input (a one-line ``apf-mj: error: ...`` on stderr, no traceback); 130 when
interrupted with Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from apf_mj import __version__
from apf_mj.controller import METHODS, Controller
from apf_mj.errors import ApfMjError, InputError, ParameterError
from apf_mj.fields import ApfParams
from apf_mj.resources import builtin_worlds, default_robot
from apf_mj.sim import PERCEPTIONS, Outcome, RunConfig, Status, run
from apf_mj.world import Pose2D, load_scenario

EXIT_REACHED = 0
EXIT_NOT_REACHED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

DEFAULT_WORLD = "clutter"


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


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _assignment(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return name.strip(), value.strip()


def resolve_world(text: str) -> Path:
    """A world path, or the shipped world of that name (``clutter``, ``empty``, ...)."""
    path = Path(text)
    if path.exists():
        return path
    worlds = builtin_worlds()
    if text in worlds:
        return worlds[text]
    raise InputError(
        f"world file {text}: no such file, and no built-in world of that name "
        f"(built-in: {', '.join(worlds)})"
    )


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="apf-mj",
        description="A differential-drive robot in MuJoCo, steered by an artificial potential "
                    "field toward a goal among obstacles it senses with rangefinders.",
    )
    parser.add_argument("--version", action="version", version=f"apf-mj {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    params = ", ".join(f"{f}={getattr(ApfParams(), f):g}" for f in ApfParams.names())
    run_parser = commands.add_parser(
        "run", help="run one scenario headless and print its outcome",
        description="Run one scenario headless: load the world, attach the robot at the start, "
                    "close the loop until the goal is reached or the run ends otherwise.",
        epilog=f"Field parameters (--set) and their defaults, from the paper: {params}. "
               "Exit codes: 0 reached, 1 other end, 2 bad input, 130 interrupted.",
    )
    run_parser.add_argument(
        "--world", default=DEFAULT_WORLD, metavar="PATH",
        help=f"world MJCF file, or a built-in world's name "
             f"({', '.join(builtin_worlds())}; default: {DEFAULT_WORLD})")
    run_parser.add_argument("--robot", type=Path, default=None, metavar="PATH",
                            help="robot MJCF file (default: models/diffbot/diffbot.xml)")
    run_parser.add_argument("--method", default="modified", metavar="NAME",
                            help=f"field method: {', '.join(METHODS)} (default: modified)")
    run_parser.add_argument("--perception", default="rangefinder", metavar="MODE",
                            help=f"{' or '.join(PERCEPTIONS)}: the robot's rays, or the exact "
                                 "geometry for comparison (default: rangefinder)")
    run_parser.add_argument("--set", dest="overrides", type=_assignment, action="append",
                            default=[], metavar="NAME=VALUE",
                            help="set a field parameter, e.g. --set eta=1.5 (repeatable)")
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
    return parser


def _summary(outcome: Outcome, rate: float) -> str:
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
    ])


def _run(args: argparse.Namespace) -> int:
    try:
        params = ApfParams().with_overrides(dict(args.overrides))
    except ParameterError as exc:
        raise ParameterError(f"--set: {exc}") from None
    if args.perception not in PERCEPTIONS:
        raise InputError(f"--perception: unknown mode {args.perception!r}; "
                         f"known: {', '.join(PERCEPTIONS)}")
    if args.method not in METHODS:
        raise InputError(f"--method: unknown method {args.method!r}; known: {', '.join(METHODS)}")
    config = RunConfig(
        control_period=1.0 / args.control_rate,
        time_limit=args.time_limit,
        goal_tolerance=args.goal_tolerance,
        perception=args.perception,
    )
    world = resolve_world(args.world)
    robot = args.robot if args.robot is not None else default_robot()
    scenario = load_scenario(world, robot, start=args.start, goal=args.goal)
    controller = Controller(args.method, params, scenario.robot.drive, scenario.robot.radius)
    outcome = run(scenario, controller, config)
    if args.json:
        record = outcome.to_dict()
        record.update(world_file=str(world), robot_file=str(robot),
                      params={f: getattr(params, f) for f in ApfParams.names()},
                      start=[scenario.start.x, scenario.start.y, scenario.start.yaw],
                      goal=scenario.goal.tolist())
        print(json.dumps(record))
    else:
        rate = 1.0 / (config.steps_per_update(scenario.model.opt.timestep)
                      * scenario.model.opt.timestep)
        print(_summary(outcome, rate))
    if outcome.status == Status.INTERRUPTED.value:
        return EXIT_INTERRUPTED
    return EXIT_REACHED if outcome.reached else EXIT_NOT_REACHED


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default: ``sys.argv[1:]``); return the exit code."""
    try:
        args = _parser().parse_args(argv)
        return _run(args)
    except ApfMjError as exc:
        print(f"apf-mj: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("apf-mj: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
