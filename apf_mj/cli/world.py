"""``apf-mj world``: make world files (random layouts, Gazebo SDF import)."""

from __future__ import annotations

import argparse
from pathlib import Path

from apf_mj.cli import common
from apf_mj.errors import InputError
from apf_mj.model import generators


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``world`` and its subcommands."""
    parser = commands.add_parser("world", help="make worlds: random layouts, SDF import",
                                 description="Make world files.")
    subcommands = parser.add_subparsers(dest="world_command", required=True,
                                        metavar="WORLD_COMMAND")
    random_parser = subcommands.add_parser(
        "random", help="random boxes and cylinders with a guaranteed free path",
        description="Write a random world of boxes and cylinders with a guaranteed free path "
                    "from start to goal for a disc of --clearance radius. The same seed gives "
                    "the same world.")
    random_parser.set_defaults(handler=execute_random)
    random_parser.add_argument("--seed", type=common.whole_number, default=0,
                               help="random seed, a whole number >= 0 (default: 0)")
    random_parser.add_argument("--density", type=common.non_negative, default=0.1, metavar="X",
                               help=f"fraction of the floor covered by obstacles, 0 to "
                                    f"{generators.MAX_DENSITY:g} (default: 0.1)")
    random_parser.add_argument("--size", type=common.positive, default=20.0, metavar="M",
                               help=f"side of the square world, {generators.MIN_SIZE:g} to "
                                    f"{generators.MAX_SIZE:g} [m] (default: 20)")
    random_parser.add_argument("--clearance", type=common.positive, default=0.25, metavar="M",
                               help=f"radius of the disc the free path is guaranteed for, below "
                                    f"{generators.EDGE_DISTANCE:g} [m] (default: 0.25)")
    random_parser.add_argument("--count", type=common.count, default=None, metavar="N",
                               help="write N worlds (seeds S, S+1, ...) into the folder -o")
    random_parser.add_argument("-o", "--out", type=Path, required=True, metavar="FILE",
                               help="world file to write (a folder with --count)")
    common.add_force_option(random_parser, "the world file (with --count: the folder's files)")

    sdf_parser = subcommands.add_parser(
        "import-sdf", help="convert a Gazebo SDF world's static boxes and cylinders",
        description="Convert the static models of a Gazebo SDF world with box, cylinder or "
                    "sphere collisions into an apf-mj world MJCF. Everything else is reported "
                    "by name and left out.")
    sdf_parser.set_defaults(handler=execute_import_sdf)
    sdf_parser.add_argument("source", type=Path, metavar="FILE.world")
    sdf_parser.add_argument("-o", "--out", type=Path, required=True, metavar="OUT.xml")
    common.add_force_option(sdf_parser, "the world file")
    sdf_parser.add_argument("--start", type=common.start_pose, default=None, metavar="X,Y,YAW",
                            help="start pose [m, m, rad] for the world's start site")
    sdf_parser.add_argument("--goal", type=common.goal_point, default=None, metavar="X,Y",
                            help="goal [m] for the world's goal site")


def execute_random(args: argparse.Namespace) -> int:
    """Write one random world, or ``--count`` of them into a folder."""
    from apf_mj.model.generators import RandomWorldParams, write_world

    with common.parameters_as_options({name: f"--{name}" for name in
                                       ("size", "density", "clearance")}):
        params = RandomWorldParams(size=args.size, density=args.density,
                                   clearance=args.clearance)
    with common.option("--seed"):
        generators.check_seed(args.seed)
    out: Path = args.out
    if args.count is None:
        if out.is_dir():
            raise InputError(f"-o {out}: is a folder (give a file, or use --count)")
        if not out.parent.is_dir():
            raise InputError(f"-o {out}: folder {out.parent} does not exist")
        length = write_world(out, args.seed, params, args.force)
        print(f"{out}: seed {args.seed}, density {args.density:g}, free path {length:.2f} m")
        return 0
    if out.exists() and not out.is_dir():
        raise InputError(f"-o {out}: is a file (--count writes a folder)")
    if not out.parent.is_dir():
        raise InputError(f"-o {out}: folder {out.parent} does not exist")
    out.mkdir(exist_ok=True)
    digits = len(str(args.seed + args.count - 1))
    for seed in range(args.seed, args.seed + args.count):
        write_world(out / f"random_{seed:0{digits}d}.xml", seed, params, args.force)
    print(f"{out}: {args.count} worlds, seeds {args.seed}..{args.seed + args.count - 1}, "
          f"density {args.density:g}")
    return 0


def execute_import_sdf(args: argparse.Namespace) -> int:
    """Convert an SDF world and say what was left out."""
    from apf_mj.model.sdf import convert

    start = None if args.start is None else (args.start.x, args.start.y, args.start.yaw)
    conversion = convert(args.source, args.out, start, args.goal, args.force)
    print(f"{args.out}: {len(conversion.shapes)} obstacles from {args.source}"
          + ("" if conversion.floor else " (no ground plane found; a floor was added)"))
    for line in conversion.skipped:
        print(f"  left out: {line}")
    if start is None or args.goal is None:
        print("  note: no --start/--goal given; give them to apf-mj run or add the sites")
    return 0
