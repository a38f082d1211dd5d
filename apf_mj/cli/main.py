"""The ``apf-mj`` command line: the parser of every command, and the one place errors end.

Exit codes: 0 the goal was reached; 1 the run ended otherwise (collision, timeout, stuck,
diverged); 2 bad input (a one-line ``apf-mj: error: ...`` on stderr, no traceback); 3 an output
could not be written to the end (a full disk: the outcome is printed, the partial file kept);
130 when interrupted with Ctrl-C, 143 with SIGTERM (the recording is finished properly either
way).

Each command is a module of this package with ``register(commands)``, which adds its parser and
sets its handler. Recording (foxglove-sdk) and reading recordings (mcap) are imported only by
the commands that use them, so ``apf-mj run --no-record`` starts quickly.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from apf_mj._version import __version__
from apf_mj.cli import bench, common, info, models, perf, recover, run, sweep, world
from apf_mj.errors import ApfMjError
from apf_mj.outputs import OutputExists

COMMANDS = (run, info, bench, sweep, world, perf, recover, models)
"""The command modules, in the order ``apf-mj --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The ``apf-mj`` parser with every command and option."""
    parser = common.Parser(
        prog="apf-mj",
        description="A differential-drive robot in MuJoCo, steered by an artificial potential "
                    "field toward a goal among obstacles it senses with rangefinders.",
    )
    parser.add_argument("--version", action="version", version=f"apf-mj {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default: ``sys.argv[1:]``); return the exit code."""
    try:
        args = build_parser().parse_args(argv)
        return int(args.handler(args))
    except ApfMjError as exc:
        hint = "; --force replaces it" if isinstance(exc, OutputExists) else ""
        print(f"apf-mj: error: {exc}{hint}", file=sys.stderr)
        return common.EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("apf-mj: interrupted", file=sys.stderr)
        return common.EXIT_INTERRUPTED
