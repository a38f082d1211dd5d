"""``apf-mj world swap | circle | corridor``: seeded multi-robot scenes."""

from __future__ import annotations

import argparse

from apf_mj.cli import common
from apf_mj.errors import one_line
from apf_mj.model import generators
from apf_mj.model.mjcf import check_world_target


def register(subcommands: argparse._SubParsersAction) -> None:
    """Add the multi-robot scenes to ``world``'s subcommands."""
    swap = subcommands.add_parser(
        "swap", help="two robots swapping places through a door",
        description="Write a world where two robots swap places through one door in a wall "
                    "across a 10 x 8 m room. The same seed gives the same world; the robot "
                    "model and method are the run's.")
    swap.set_defaults(handler=execute_scene, scene="swap")
    swap.add_argument("--door", type=common.positive, default=1.2, metavar="M",
                      help="the door's width, 0.5 to 4 [m] (default: 1.2)")
    circle = subcommands.add_parser(
        "circle", help="4-8 robots on a circle, each going to its antipode",
        description="Write a world where robots stand evenly spaced on a circle of 3-3.5 m "
                    "radius and each goes to the point opposite. The same seed gives the "
                    "same world.")
    circle.set_defaults(handler=execute_scene, scene="circle")
    circle.add_argument("--robots", type=common.whole_number, default=8, metavar="N",
                        help="how many robots, 4 to 8 (default: 8)")
    corridor = subcommands.add_parser(
        "corridor", help="robots passing each other in a corridor",
        description="Write a world where robots start at both ends of a corridor 12 m long "
                    "and 1.6-2.4 m wide and each goes to the other end. The same seed gives "
                    "the same world.")
    corridor.set_defaults(handler=execute_scene, scene="corridor")
    corridor.add_argument("--robots", type=common.whole_number, default=2, metavar="N",
                          help="how many robots, 2 to 4 (default: 2)")
    corridor.add_argument("--people", type=common.whole_number, default=0, metavar="N",
                          help="how many people walk up and down the corridor, 0 to 6 "
                               "(default: 0)")
    for parser in (swap, circle, corridor):
        parser.add_argument("--seed", type=common.whole_number, default=0,
                            help="random seed, a whole number >= 0 (default: 0)")
        parser.add_argument("-o", "--out", type=common.file_path, required=True, metavar="FILE",
                            help="world file to write")
        common.add_force_option(parser, "the world file")


def execute_scene(args: argparse.Namespace) -> int:
    """Write one multi-robot scene."""
    from apf_mj.model import fleet_scenes

    with common.option("--seed"):
        generators.check_seed(args.seed)
    check_world_target(args.out, args.force)
    if args.scene == "swap":
        with common.parameters_as_options({"door": "--door"}):
            text = fleet_scenes.swap(args.seed, args.door)
        what = f"2 robots through a {args.door:g} m door"
    elif args.scene == "circle":
        with common.parameters_as_options({"robots": "--robots"}):
            text = fleet_scenes.circle(args.seed, args.robots)
        what = f"{args.robots} robots"
    else:
        with common.parameters_as_options({"robots": "--robots", "people": "--people"}):
            text = fleet_scenes.corridor(args.seed, args.robots, args.people)
        what = f"{args.robots} robots" + (f", {args.people} people" if args.people else "")
    generators.write_whole(args.out, text, args.force)
    print(f"{one_line(str(args.out))}: {args.scene}, seed {args.seed}, {what}")
    return 0
