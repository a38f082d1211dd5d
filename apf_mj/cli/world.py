"""``apf-mj world``: make world files (random and indoor layouts, multi-robot scenes, imports)."""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable
from pathlib import Path

from apf_mj.cli import common, world_fleet
from apf_mj.errors import InputError, counted, one_line
from apf_mj.model import generators
from apf_mj.model.mjcf import WORLD_SUFFIX, check_world_target
from apf_mj.nav.params import plain_number, shown_number
from apf_mj.outputs import names_a_folder


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``world`` and its subcommands."""
    parser = commands.add_parser("world", help="make worlds: random and indoor layouts, SDF "
                                 "and ROS map import",
                                 description="Make world files.")
    subcommands = parser.add_subparsers(dest="world_command", required=True,
                                        metavar="WORLD_COMMAND")
    random_parser = subcommands.add_parser(
        "random", help="random boxes and cylinders, or an indoor layout, with a guaranteed "
                       "free path",
        description="Write a random world of boxes and cylinders with a guaranteed free path "
                    "from start to goal for a disc of --clearance radius; with --layout, an "
                    "indoor world of walls 0.5 m tall (rooms, office, maze or hall) up to "
                    "40 x 40 m. The same seed gives the same world.")
    random_parser.set_defaults(handler=execute_random)
    random_parser.add_argument("--seed", type=common.whole_number, default=0,
                               help="random seed, a whole number >= 0 (default: 0)")
    random_parser.add_argument("--layout", choices=("rooms", "office", "maze", "hall"),
                               default=None,
                               help="an indoor layout: rooms joined by doors, an office of "
                                    "corridors and rooms, a grid maze, or a hall with pillars "
                                    "and counters (default: scattered boxes and cylinders); "
                                    "--density does not go with it")
    random_parser.add_argument("--density", type=common.non_negative, default=None, metavar="X",
                               help=f"fraction of the floor covered by obstacles, 0 to "
                                    f"{generators.MAX_DENSITY:g} (default: 0.1)")
    random_parser.add_argument("--size", type=common.positive, default=20.0, metavar="M",
                               help=f"side of the square world, {generators.MIN_SIZE:g} to "
                                    f"{generators.MAX_SIZE:g} [m] (default: 20)")
    random_parser.add_argument("--clearance", type=common.positive, default=None, metavar="M",
                               help=f"radius of the disc the free path is guaranteed for, below "
                                    f"{generators.EDGE_DISTANCE:g} [m], below 0.4 with --layout "
                                    f"(default: 0.25; 0.32 with --layout, so the jackal fits)")
    random_parser.add_argument("--count", type=common.count, default=None, metavar="N",
                               help="write N worlds (seeds S, S+1, ...) into the folder -o; "
                                    "at most 100000")
    random_parser.add_argument("-o", "--out", type=_out_text, required=True, metavar="FILE",
                               help="world file to write (a folder with --count)")
    random_parser.add_argument("--movers", type=common.whole_number, default=0, metavar="N",
                               help="add N movers: cylinders on smooth random curves, or with "
                                    "--layout people walking between rooms; at most 200, and "
                                    "as many as cover 0.4 of the floor (default: 0)")
    random_parser.add_argument("--mover-speed", type=speed_range, default=None,
                               metavar="LO-HI",
                               help="the movers' speeds are drawn from LO to HI [m/s], or all "
                                    "are one speed V (default: 0.5-1.5)")
    common.add_force_option(random_parser, "the world file (with --count: the folder's files)")

    dyn_parser = subcommands.add_parser(
        "dynabarn", help="a DynaBARN-like world: 2-5 cylinders moving across the robot's way",
        description="Write a DynaBARN-like world on open floor: 2 to 5 cylinders of 0.5 m "
                    "radius run smooth closed random curves at 0.3-1.5 m/s through the 20 x "
                    "20 m box that the robot crosses from the BARN challenge's dynamic start "
                    "(11, 0), facing -x, to its goal (-9, 0). With --compact the same "
                    "cylinders crowd an 8 x 7 m box between static BARN's start (-2.25, 3) "
                    "and goal (-2.25, 13). The same seed gives the same world.")
    dyn_parser.set_defaults(handler=execute_dynabarn)
    dyn_parser.add_argument("--seed", type=common.whole_number, default=0,
                            help="random seed, a whole number >= 0 (default: 0)")
    dyn_parser.add_argument("--compact", action="store_true",
                            help="the compact variant: static BARN's start and goal, 10 m "
                                 "apart, the cylinders in an 8 x 7 m box between them")
    dyn_parser.add_argument("-o", "--out", type=common.file_path, required=True, metavar="FILE")
    common.add_force_option(dyn_parser, "the world file")

    world_fleet.register(subcommands)

    sdf_parser = subcommands.add_parser(
        "import-sdf", help="convert a Gazebo SDF world's static boxes and cylinders",
        description="Convert the static models of a Gazebo SDF world with box, cylinder or "
                    "sphere collisions into an apf-mj world MJCF. Everything else is reported "
                    "by name and left out.")
    sdf_parser.set_defaults(handler=execute_import_sdf)
    sdf_parser.add_argument("source", type=common.path, metavar="FILE.world")
    sdf_parser.add_argument("-o", "--out", type=common.file_path, required=True, metavar="OUT.xml")
    common.add_force_option(sdf_parser, "the world file")
    sdf_parser.add_argument("--start", type=common.start_pose, default=None, metavar="X,Y,YAW",
                            help="start pose [m, m, rad] for the world's start site")
    sdf_parser.add_argument("--goal", type=common.goal_point, default=None, metavar="X,Y",
                            help="goal [m] for the world's goal site")

    map_parser = subcommands.add_parser(
        "import-map", help="convert a ROS map_server map (YAML with a PGM or PNG) into walls",
        description="Convert a ROS map_server occupancy map (its YAML and a PGM or PNG image) "
                    "into an apf-mj world: occupied cells (and unknown ones, unless --unknown "
                    "free) become wall boxes merged into rectangles. The start and goal are in "
                    "the map frame; they must lie on the map and off the walls, joined by a "
                    "free path for a disc of --clearance radius. Nothing is written otherwise.")
    map_parser.set_defaults(handler=execute_import_map)
    map_parser.add_argument("source", type=common.path, metavar="MAP.yaml")
    map_parser.add_argument("-o", "--out", type=common.file_path, required=True, metavar="OUT.xml")
    common.add_force_option(map_parser, "the world file")
    map_parser.add_argument("--start", type=common.start_pose, required=True, metavar="X,Y,YAW",
                            help="start pose in the map frame [m, m, rad]")
    map_parser.add_argument("--goal", type=common.goal_point, required=True, metavar="X,Y",
                            help="goal in the map frame [m]")
    map_parser.add_argument("--height", type=common.positive, default=None, metavar="H",
                            help="height of the walls [m] (default: 0.5)")
    map_parser.add_argument("--inflate", type=common.non_negative, default=None, metavar="M",
                            help="grow occupied space by this much on every side [m] "
                                 "(default: 0)")
    map_parser.add_argument("--unknown", choices=("wall", "free"), default=None,
                            help="what the map's unknown cells are (default: wall)")
    map_parser.add_argument("--clearance", type=common.positive, default=None, metavar="M",
                            help="radius of the disc the free path is checked for [m] "
                                 "(default: 0.2, the diffbot's footprint)")


def speed_range(text: str) -> tuple[float, float]:
    """``LO-HI``: two speeds [m/s], or one for both (the command checks their range).

    The two are split at the first minus sign that is no number's own: ``1e-3`` is one speed
    (an exponent's), and so is ``-1`` (a sign, refused as out of range).
    """
    cut = next((i for i, c in enumerate(text) if c == "-" and i > 0 and text[i - 1] not in "eE"),
               None)
    lo, hi = (text, text) if cut is None else (text[:cut], text[cut + 1:])
    try:
        return float(plain_number(lo)), float(plain_number(hi))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LO-HI, two speeds such as 0.5-1.5, got "
                                         f"{shown_number(text)}") from None


def execute_dynabarn(args: argparse.Namespace) -> int:
    """Write one DynaBARN-like world."""
    from apf_mj.model.moving_worlds import dynabarn

    with common.option("--seed"):
        generators.check_seed(args.seed)
    check_world_target(args.out, args.force)
    text, count = dynabarn(args.seed, compact=args.compact)
    generators.write_whole(args.out, text, args.force)
    print(f"{one_line(str(args.out))}: seed {args.seed}, {count} moving cylinders")
    return 0


MAX_COUNT = 100_000
"""Most worlds one ``world random --count`` writes."""

FILE_SUFFIXES = (WORLD_SUFFIX, ".mcap")
"""What a new folder of ``--count`` worlds may not be named with: the files apf-mj writes."""


def _out_text(text: str) -> str:
    """``-o`` of ``world random`` as given: a path (:func:`common.path`), kept as text.

    A file's path with ``--count`` absent, a folder's with it: whether it ends in a separator
    (the form of a folder's path, :func:`~apf_mj.outputs.names_a_folder`) is told only once
    ``--count`` is known, and a :class:`~pathlib.Path` would drop that separator.
    """
    common.path(text)
    return text


def execute_random(args: argparse.Namespace) -> int:
    """Write one random world, or ``--count`` of them into a folder."""
    given = {} if args.clearance is None else {"clearance": args.clearance}
    from apf_mj.model import moving_worlds

    # An option of a part left off would be ignored without a word: refused.
    if args.mover_speed is not None and not args.movers:
        raise InputError("--mover-speed paces --movers; add --movers N, or drop --mover-speed")
    if args.density is not None and args.layout is not None:
        raise InputError(f"--density is the share of scattered obstacles; --layout "
                         f"{args.layout} has walls and furniture instead: drop --density")
    speed = {} if args.mover_speed is None else {"speed": args.mover_speed}
    with common.parameters_as_options({"count": "--movers", "speed": "--mover-speed"}):
        movers = moving_worlds.MoverParams(args.movers, **speed)
    if args.layout is not None:
        from apf_mj.model import indoor

        with common.parameters_as_options({name: f"--{name}" for name in
                                           ("layout", "size", "clearance")}):
            layout = indoor.IndoorParams(layout=args.layout, size=args.size, **given)
        write = functools.partial(indoor.write_world, params=layout, overwrite=args.force)
        if movers.count:
            write = functools.partial(_write_moving, moving_worlds.indoor_with_people,
                                      params=layout, movers=movers, overwrite=args.force)
        prefix, what = args.layout, f"layout {args.layout}"
    else:
        with common.parameters_as_options({name: f"--{name}" for name in
                                           ("size", "density", "clearance")}):
            scattered = generators.RandomWorldParams(
                size=args.size, **given, **({} if args.density is None
                                            else {"density": args.density}))
        write = functools.partial(generators.write_world, params=scattered,
                                  overwrite=args.force)
        if movers.count:
            write = functools.partial(_write_moving, moving_worlds.scattered_with_movers,
                                      params=scattered, movers=movers, overwrite=args.force)
        prefix, what = "random", f"density {scattered.density:g}"
    if movers.count:
        what += f", {movers.count} movers at {movers.speed[0]:g}-{movers.speed[1]:g} m/s"
    with common.option("--seed"):
        generators.check_seed(args.seed)
    out = Path(args.out)
    if args.count is None:
        if names_a_folder(args.out):
            raise InputError(f"-o: expected a file, got {args.out!r}, a folder's path")
        if out.is_dir():
            raise InputError(f"-o {out}: is a folder (give a file, or use --count)")
        if not out.parent.is_dir():
            raise InputError(f"-o {out}: folder {out.parent} does not exist")
        length = write(out, args.seed)
        print(f"{one_line(str(out))}: seed {args.seed}, {what}, free path {length:.2f} m")
        return 0
    if args.count > MAX_COUNT:
        raise InputError(f"--count {args.count}: at most {MAX_COUNT:,} worlds at once")
    if out.exists() and not out.is_dir():
        raise InputError(f"-o {out}: is a file (--count writes a folder)")
    if not out.exists() and out.suffix.lower() in FILE_SUFFIXES:
        raise InputError(f"-o {out}: names a {out.suffix} file, but --count writes a folder of "
                         f"worlds; name the folder {out.with_suffix('').name}")
    if not out.parent.is_dir():
        raise InputError(f"-o {out}: folder {out.parent} does not exist")
    digits = len(str(args.seed + args.count - 1))
    seeds = range(args.seed, args.seed + args.count)

    def target(seed: int) -> Path:
        return out / f"{prefix}_{seed:0{digits}d}.xml"

    if out.is_dir():
        for seed in seeds:  # every file refused before any is written
            check_world_target(target(seed), args.force)
    try:
        out.mkdir(exist_ok=True)
    except OSError as exc:
        raise InputError(f"-o {out}: cannot be created ({exc.strerror})") from None
    for seed in seeds:
        write(target(seed), seed)
    seeds_said = f"seed {args.seed}" if args.count == 1 else \
        f"seeds {args.seed}..{args.seed + args.count - 1}"
    print(f"{one_line(str(out))}: {counted(args.count, 'world')}, {seeds_said}, {what}")
    return 0


def _write_moving(make: Callable[..., tuple[str, float]], path: Path, seed: int,
                  params: object, movers: object, overwrite: bool) -> float:
    """Write the world ``make`` gives for ``seed``; its free path's length [m]."""
    check_world_target(path, overwrite)
    text, length = make(seed, params, movers)
    generators.write_whole(path, text, overwrite)
    return length


def execute_import_sdf(args: argparse.Namespace) -> int:
    """Convert an SDF world and say what was left out."""
    from apf_mj.model.sdf import convert

    start = None if args.start is None else (args.start.x, args.start.y, args.start.yaw)
    with common.given_poses():
        conversion = convert(args.source, args.out, start, args.goal, args.force)
    print(f"{one_line(str(args.out))}: {counted(len(conversion.shapes), 'obstacle')} from "
          f"{one_line(str(args.source))}"
          + ("" if conversion.floor else " (no ground plane found; a floor was added)"))
    for line in conversion.skipped:
        print(f"  left out: {line}")
    if start is None or args.goal is None:
        print("  note: no --start/--goal given; give them to apf-mj run or add the sites")
    return 0


def execute_import_map(args: argparse.Namespace) -> int:
    """Convert a ROS map into a world and say what it made."""
    from apf_mj.model.rosmap import MapImportParams, convert

    options = {"height": "--height", "inflate": "--inflate", "unknown": "--unknown",
               "clearance": "--clearance"}
    given = {name: getattr(args, name) for name in options if getattr(args, name) is not None}
    with common.parameters_as_options(options):
        params = MapImportParams(**given)
    start = (args.start.x, args.start.y, args.start.yaw)
    result = convert(args.source, args.out, start, args.goal, params, args.force)
    print(f"{one_line(str(args.out))}: {counted(result.boxes, 'wall box')} from "
          f"{one_line(str(args.source))} ({result.shape[0]} x "
          f"{result.shape[1]} cells of {result.resolution:g} m), free path {result.length:.2f} m")
    return 0
