"""``apf-mj run``: one scenario headless, its outcome printed, recorded to MCAP."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from apf_mj import stops
from apf_mj.cli import common
from apf_mj.errors import InputError, counted, one_line
from apf_mj.model.resources import builtin_worlds
from apf_mj.nav.drive import HeadingParams
from apf_mj.nav.escape_params import EscapeParams
from apf_mj.nav.fields import ApfParams
from apf_mj.nav.methods import METHOD_NAMES, controller_for, robot_settings, settings_now
from apf_mj.nav.params import field_names
from apf_mj.nav.policy import file_label
from apf_mj.outputs import OutputBusy, OutputExists, partial_path
from apf_mj.record.observers import LiveOptions, RunObservers, run_observers
from apf_mj.sim.config import PERCEPTIONS, RunConfig
from apf_mj.sim.limits import CHECKED, check_run
from apf_mj.sim.loop import run
from apf_mj.sim.outcome import Outcome, Status

MIN_CAMERA_RATE = 0.01
"""The slowest ``--camera-rate`` [Hz]: a frame every 100 s of simulated time."""

RUN_OPTIONS = {"control_period": "--control-rate", "time_limit": "--time-limit",
               "goal_tolerance": "--goal-tolerance", "perception": "--perception"}
"""The option that sets each :class:`~apf_mj.sim.config.RunConfig` field ``run`` takes."""

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from apf_mj.model.world import Scenario
    from apf_mj.record.camera import CameraRecorder, Cameras
    from apf_mj.record.video import VideoFile


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``run`` and its options."""
    params = ", ".join(f"{f}={getattr(ApfParams(), f):g}" for f in ApfParams.names())
    escape = ", ".join(f"{f}={getattr(EscapeParams(), f):g}" for f in field_names(EscapeParams()))
    heading = ", ".join(f"{f}={getattr(HeadingParams(), f):g}"
                        for f in field_names(HeadingParams()))
    parser = commands.add_parser(
        "run", help="run one scenario headless and print its outcome",
        description="Run one scenario headless: load the world, attach the robot at the start, "
                    "close the loop until the goal is reached or the run ends otherwise.",
        epilog=f"Field parameters (--set) and their defaults, from the paper: {params}. "
               f"Escape-method parameters: {escape}. Heading control: {heading}. "
               "Body: circle_fraction=0 (the robot's circle is its half width; 1: the circle "
               "it fits in). "
               "Sensor noise (off by default; a robot file may set it as custom numerics of "
               "these names): range_noise [m], angle_noise [rad], dropout, spurious "
               "(probabilities per ray), noise_seed. "
               "Exit codes: 0 reached, 1 other end, 2 bad input, 3 an output could not be "
               "written (a full disk), 130 interrupted (Ctrl-C), 143 terminated (SIGTERM), "
               "129 hung up (SIGHUP: the terminal closed), 141 its output's reader stopped "
               "(a closed pipe).",
    )
    parser.set_defaults(handler=execute)
    parser.add_argument(
        "--world", default=common.DEFAULT_WORLD, metavar="PATH",
        help=f"world MJCF file, or a built-in world's name "
             f"({', '.join(builtin_worlds())}; default: {common.DEFAULT_WORLD})")
    common.add_robot_option(parser)
    parser.add_argument("--method", type=common.method, default="modified", metavar="NAME",
                        help=f"method: {', '.join(METHOD_NAMES)}, or a learned policy: "
                             "policy:PATH.zip (Stable-Baselines3) or policy:MODULE:FUNCTION "
                             "(observation -> action; docs/rl.md) (default: modified)")
    parser.add_argument("--perception", default="rangefinder", metavar="MODE",
                        help=f"{' or '.join(PERCEPTIONS)}: the robot's rays, or the exact "
                             "geometry for comparison (default: rangefinder)")
    common.add_settings_options(parser)
    parser.add_argument("--start", type=common.start_pose, default=None, metavar="X,Y,YAW",
                        help="start pose [m, m, rad]; overrides the world's start site")
    parser.add_argument("--goal", type=common.goal_point, default=None, metavar="X,Y",
                        help="goal position [m]; overrides the world's goal site")
    defaults = RunConfig()
    parser.add_argument("--time-limit", type=common.positive, default=defaults.time_limit,
                        metavar="S", help=f"simulated-time limit [s] "
                                          f"(default: {defaults.time_limit:g})")
    parser.add_argument("--control-rate", type=common.positive,
                        default=1.0 / defaults.control_period, metavar="HZ",
                        help=f"controller updates per second of simulated time, rounded to "
                             f"whole physics steps, one at least (default: "
                             f"{1.0 / defaults.control_period:g})")
    parser.add_argument("--goal-tolerance", type=common.positive,
                        default=defaults.goal_tolerance, metavar="M",
                        help=f"distance to the goal that counts as reached [m] "
                             f"(default: {defaults.goal_tolerance:g})")
    parser.add_argument("--json", action="store_true",
                        help="print the outcome as one JSON object")
    record = parser.add_argument_group("recording and live view")
    record.add_argument("--out", type=common.path, default=None, metavar="PATH",
                        help="MCAP file to record to (default: "
                             "logs/<UTC time>_<world>_<method>.mcap)")
    record.add_argument("--no-record", action="store_true", help="do not record")
    common.add_force_option(record, "the recording")
    record.add_argument("--live", action="store_true",
                        help="also serve the run live over Foxglove's WebSocket protocol")
    record.add_argument("--live-host", default=None, metavar="HOST",
                        help="address the live server listens on (default: 127.0.0.1)")
    record.add_argument("--live-port", type=common.port, default=None, metavar="PORT",
                        help="port of the live server (default: 8765; 0 picks a free one)")
    record.add_argument("--live-speed", type=common.non_negative, default=None, metavar="X",
                        help="with --live: pace the run at X times real time; 0 runs unpaced "
                             "(default: 1)")
    record.add_argument("--camera", action="append", default=[],
                        metavar="chase|top|overview|NAME",
                        help="also record MuJoCo's rendered frames of this camera (chase or "
                             "top, which follow the robot; overview, the whole world from "
                             "above; or a camera of the world or robot) as JPEG on "
                             "/camera/NAME; repeatable; needs the render extra and offscreen "
                             "OpenGL (EGL or OSMesa)")
    record.add_argument("--camera-rate", type=common.positive, default=None, metavar="HZ",
                        help="frames per second of simulated time, per camera (default: 10)")
    record.add_argument("--video", type=common.file_path, default=None, metavar="FILE.mp4",
                        help="also write the frames of the first --camera (default: chase; "
                             "overview for a world of several robots unless --follow is "
                             "given) to a video file, H.264 at --camera-rate; needs the "
                             "render extra; --force replaces an existing file")
    record.add_argument("--viewer", action="store_true",
                        help="also show the run in MuJoCo's own viewer, paced to real time, "
                             "with the goal and the sensed points drawn (needs a display)")
    record.add_argument("--follow", default=None, metavar="NAME",
                        help="in a world of several robots: the robot that the chase, top and "
                             "robot cameras and the viewer follow, by its name in the world "
                             "file (default: the first)")


def summary(outcome: Outcome, rate: float, recording: Path | None,
            unfinished: Path | None = None) -> str:
    """The outcome as the lines ``apf-mj run`` prints."""
    clearance = "     n/a   (no obstacles)" if outcome.min_clearance is None else (
        f"{outcome.min_clearance:8.3f} m")
    head = f"{outcome.status}: {one_line(outcome.world)} with the {outcome.method} field " \
           f"({outcome.perception})"
    if outcome.detail:
        head += f" - {outcome.detail}"
    if outcome.at_fault is not None:
        head += " (driving into it)" if outcome.at_fault else " (hit while standing still)"
    factor = outcome.realtime_factor
    movers = [] if outcome.min_mover_distance is None else [
        f"  nearest mover   {outcome.min_mover_distance:8.3f} m"]
    return "\n".join([
        head,
        f"  sim time        {outcome.sim_time:8.2f} s   "
        f"{outcome.iterations} controller updates at {rate:g} Hz",
        f"  path length     {outcome.path_length:8.2f} m",
        f"  min clearance   {clearance}",
        f"  final distance  {outcome.final_distance:8.3f} m",
        *movers,
        f"  wall time       {outcome.wall_time:8.2f} s   "
        + (f"{factor:.0f}x real time" if factor >= 10 else f"{factor:.2g}x real time"),
        f"  recording       {one_line(str(recording)) if recording is not None else 'off'}"
        if unfinished is None else f"  recording       unfinished: {one_line(str(unfinished))}",
    ])


LATER_DEFAULTS = {"live_host": "127.0.0.1", "live_port": 8765, "live_speed": 1.0,
                 "camera_rate": 10.0}
"""The live server's and the cameras' settings where their options are not given."""


def execute(args: argparse.Namespace) -> int:
    """Run the scenario; the exit code says how it ended."""
    # An option of a part left off would be ignored without a word: refused, as --out is.
    if args.live_speed is not None and not args.live:
        raise InputError("--live-speed paces the live view; add --live, or drop --live-speed")
    for option in ("--live-host", "--live-port"):
        if getattr(args, option[2:].replace("-", "_")) is not None and not args.live:
            raise InputError(f"{option} is the live server's; add --live, or drop {option}")
    if args.camera_rate is not None and not (args.camera or args.video):
        raise InputError("--camera-rate paces --camera or --video; add one, or drop "
                         "--camera-rate")
    for name, default in LATER_DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, default)
    settings = common.settings(args)
    with common.parameters_as_options(RUN_OPTIONS):
        config = RunConfig(
            control_period=1.0 / args.control_rate,
            time_limit=args.time_limit,
            goal_tolerance=args.goal_tolerance,
            perception=args.perception,
        )
    world = common.resolve_world(args.world)
    robot = common.robot_file(args)
    from apf_mj.model.fleet import is_fleet_world

    if is_fleet_world(world):
        from apf_mj.cli import run_fleet

        return run_fleet.execute(args, world, robot, settings, config)
    if args.follow is not None:
        raise InputError(f"--follow: chooses one robot of a world of several; {world} has one "
                         "robot, which the cameras follow; drop --follow")
    scenario = common.load(world, robot, args.start, args.goal)
    settings = robot_settings(scenario.robot, settings.for_world(bool(scenario.movers)))
    controller = controller_for(scenario.robot, args.method, settings)
    # Checked before any file is opened: a control rate too low, a map too big for the world.
    with common.option("--control-rate"):
        config.steps_per_update(scenario.model.opt.timestep)
    check_map(scenario, controller)
    cameras = make_cameras(args, scenario)
    video = open_video(args, cameras, (world, robot))
    camera: CameraRecorder | None = None
    opened: RunObservers | None = None
    try:  # the partial files go, whatever stops the run before it is finished
        viewer = None
        if args.viewer:
            from apf_mj.record.viewer import MujocoViewer

            viewer = MujocoViewer()  # no display: an error now, before any file is opened
        # From the moment the recording is opened, a signal ends the run (at its first update)
        # instead of interrupting it: the file is finished whole, never left half-opened.
        with common.signals_end_the_run() as stop:
            opened = _observers(args, scenario.name, (world, robot))
            if cameras is not None:
                from apf_mj.record.camera import CameraRecorder

                context = next((o.context for o in opened.observers
                                if hasattr(o, "context")), None)
                camera = CameraRecorder(cameras, context if args.camera else None, video)
                opened.observers.append(camera)
            if viewer is not None:
                opened.observers.append(viewer)
            for observer in opened.observers:
                if hasattr(observer, "stop_when"):
                    observer.stop_when = stop  # the live pacing stops waiting on a signal
            outcome = run(scenario, controller, config, opened.observers, stop,
                          inbox=opened.inbox)
    except BaseException:
        # An error part way (a policy that fails, say) ends the command: no half-written file.
        if video is not None:
            video.discard()
        if opened is not None:
            opened.discard()
        raise
    # A recording that could not be finished is still its partial file: no more is promised.
    recording = opened.recording
    unfinished = (None if recording is None or opened.failure is None
                  else partial_path(recording))
    if unfinished is not None:
        recording = None
    outcome = outcome.with_settings(settings_now(controller, settings), recording, unfinished)
    if args.json:
        print(json.dumps(outcome.to_dict()))
    else:
        rate = 1.0 / (config.steps_per_update(scenario.model.opt.timestep)
                      * scenario.model.opt.timestep)
        print(summary(outcome, rate, recording, unfinished))
    failed = report_video(camera, video)
    if failed is not None:
        return failed
    if opened.failure is not None:
        print(f"apf-mj: error: {one_line(opened.failure)} (apf-mj recover salvages it)",
              file=sys.stderr)
        return common.EXIT_WRITE_FAILED
    if outcome.status == Status.INTERRUPTED.value:
        return stops.exit_code(outcome.detail)
    return common.EXIT_REACHED if outcome.reached else common.EXIT_NOT_REACHED


def check_map(scenario: Scenario, controller: object) -> None:
    """:func:`~apf_mj.sim.limits.check_run`, an error naming the ``--set`` of its setting."""
    with common.parameters_as_options({name: f"--set {name}" for name in CHECKED}):
        check_run(scenario, controller)


def default_recording(world_name: str, method: str) -> Path:
    """A new file in the logs folder for a run of ``method`` in ``world_name``.

    Raises:
        InputError: The logs folder cannot be created (a file of that name, say).
    """
    from apf_mj.outputs import make_folder
    from apf_mj.record.writer import default_path

    try:
        make_folder(common.DEFAULT_LOGS.absolute(), "logs folder")
    except InputError as exc:
        raise InputError(f"{exc}; use --out or --no-record") from None
    return default_path(common.DEFAULT_LOGS, world_name, file_label(method))


def recording_target(args: argparse.Namespace, world_name: str) -> tuple[Path | None, str]:
    """The file ``--out`` and ``--no-record`` ask for (None: no recording), and its label.

    Raises:
        InputError: Both are given, ``--out`` ends as a video does (``.mp4``), or the
            default's logs folder cannot be created.
    """
    if args.no_record and args.out is not None:
        raise InputError("--out goes with recording; drop --no-record or --out")
    if args.no_record:
        return None, "recording"
    if args.out is not None:
        from apf_mj.record.video import check_recording_name

        check_recording_name(args.out, "--out", f", or give --video {args.out} for a video")
        return args.out, "--out"
    return default_recording(world_name, args.method), "recording"


def _observers(args: argparse.Namespace, world_name: str,
               inputs: tuple[Path, ...]) -> RunObservers:
    """Recording and live server as the options ask; files and ports opened now."""
    record, label = recording_target(args, world_name)
    live = live_options(args)
    while True:
        try:
            # Camera frames go to the run's own Foxglove context: no recording process then.
            opened = run_observers(record, live, label, args.force, inputs,
                                   background=not args.camera)
            break
        except (OutputBusy, OutputExists):
            if args.out is not None or record is None:
                raise
            # Another run took the default name this very second: take the next one.
            record = default_recording(world_name, args.method)
    if opened.live_port is not None:
        announce_live(args.live_host, opened.live_port)
    return opened


def live_options(args: argparse.Namespace) -> LiveOptions | None:
    """The live server's options, checked; None without ``--live``."""
    if not args.live:
        return None
    from apf_mj.record.live import check_speed

    with common.option("--live-speed"):
        check_speed(args.live_speed)
    if not args.live_host.strip():
        raise InputError("--live-host: empty; give an address of this machine, such as "
                         "127.0.0.1")
    return LiveOptions(args.live_host, args.live_port, args.live_speed, end=args.time_limit)


def announce_live(host: str, port: int) -> None:
    """Say on stderr where the live server serves; warn if other machines can reach it.

    Said once the server is up: an address it cannot serve on is refused before.
    """
    if not _loopback(host):
        print(f"apf-mj: warning: the live server on {host} is reachable from other "
              "machines, and it has no authentication: anyone who can reach it sees the run",
              file=sys.stderr)
    shown = f"[{host}]" if ":" in host else host  # an IPv6 address, as a URL writes it
    print(f"apf-mj: serving live on ws://{shown}:{port} "
          "(Foxglove: Open connection > Foxglove WebSocket)", file=sys.stderr)


def make_cameras(args: argparse.Namespace, scenario: Scenario, default: str = "chase",
                 goals: Sequence[ArrayLike] | None = None) -> Cameras | None:
    """The ``--camera`` cameras and their renderer, made before any file is opened.

    Args:
        args: The options.
        scenario: The world, and the robot the cameras follow.
        default: The camera of a ``--video`` without ``--camera``.
        goals: The goals (x, y) [m] the overview shows; the scenario's if not given.
    """
    if not args.camera and args.video is None:
        return None
    if args.camera and args.no_record and not args.live and args.video is None:
        # With --video, --camera only chooses the video's camera: no recording needed.
        raise InputError("--camera goes with a recording or --live, or with --video; drop "
                         "--no-record")
    from apf_mj.record.camera import CameraOptions, Cameras

    # The rate the controller runs at: its period a whole number of physics steps (700 Hz
    # asked of a 500 Hz physics is 500 Hz).
    timestep = scenario.model.opt.timestep
    control = 1.0 / (RunConfig(control_period=1.0 / args.control_rate)
                     .steps_per_update(timestep) * timestep)
    if args.camera_rate > control * (1 + 1e-9) or args.camera_rate < MIN_CAMERA_RATE:
        # A frame is rendered at a controller update at most: a faster rate gave a video
        # that played too fast (at 1e9 Hz, one no player decodes); a slower one than a
        # frame in 100 s, a video of no frame rate.
        raise InputError(f"--camera-rate {args.camera_rate:g}: from {MIN_CAMERA_RATE:g} Hz to "
                         f"the control rate, {control:g} Hz (a frame is rendered at a "
                         "controller update at most)")
    names = tuple(args.camera or [default])
    with common.option("--camera" if args.camera else "--video"):  # the option given
        return Cameras(scenario, CameraOptions(names, args.camera_rate), goals)


def open_video(args: argparse.Namespace, cameras: Cameras | None,
               inputs: tuple[Path, ...]) -> VideoFile | None:
    """The ``--video`` file, opened now, as an output like the recording (``--force``)."""
    if args.video is None or cameras is None:
        return None
    from apf_mj.record.video import VideoFile

    if args.out is not None and not args.no_record and (
            args.video.absolute() == args.out.absolute()
            or args.video.resolve() == args.out.resolve()):
        raise InputError(f"--video {args.video}: is also the recording (--out); give each "
                         "its own file")
    options = cameras.options
    with common.option("--video"):
        return VideoFile(args.video, options.names[0], options.rate, options.width,
                         options.height, args.force, inputs)


def report_video(camera: CameraRecorder | None, video: VideoFile | None) -> int | None:
    """Say on stderr what became of the video; the exit code if it could not be written."""
    if camera is not None and camera.failure is not None:
        print(f"apf-mj: error: {one_line(camera.failure)}", file=sys.stderr)
        return common.EXIT_WRITE_FAILED
    if video is not None:
        print(f"apf-mj: video {one_line(str(video.path))}: {counted(video.frames, 'frame')} "
              f"({video.codec})",
              file=sys.stderr)
    return None


def _loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address or name, reachable from this machine only."""
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
