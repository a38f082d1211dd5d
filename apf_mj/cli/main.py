"""The ``apf-mj`` command line: the parser of every command, and the one place errors end.

Exit codes: 0 the goal was reached; 1 the run ended otherwise (collision, timeout, stuck,
diverged); 2 bad input (a one-line ``apf-mj: error: ...`` on stderr, no traceback); 3 an output
could not be written to the end (a full disk: the outcome is printed, the partial file kept);
130 when interrupted with Ctrl-C, 143 with SIGTERM, 129 with SIGHUP (the terminal closed; the
recording is finished properly each way).

Each command is a module of this package with ``register(commands)``, which adds its parser and
sets its handler. Recording (foxglove-sdk) and reading recordings (mcap) are imported only by
the commands that use them, so ``apf-mj run --no-record`` starts quickly.
"""

from __future__ import annotations

import argparse
import errno
import functools
import os
import re
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import TextIO

from apf_mj import stops
from apf_mj._version import __version__
from apf_mj.cli import bench, common, info, models, perf, recover, run, sweep, world
from apf_mj.cli.parser import ONCE_NOTE
from apf_mj.errors import ApfMjError, one_line
from apf_mj.outputs import TOO_LONG, OutputExists, WriteFailed, write_reason

POSE_OPTIONS = ("--start", "--goal")
"""Options whose value (a pose, a point) may start with a minus sign."""

FULL = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)
"""Error numbers of a write that found no room: a full disk, a file size limit, a quota."""

COMMANDS = (run, info, bench, sweep, world, perf, recover, models)
"""The command modules, in the order ``apf-mj --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The ``apf-mj`` parser with every command and option."""
    parser = common.Parser(
        prog="apf-mj",
        description="A differential-drive robot in MuJoCo, steered by an artificial potential "
                    "field toward a goal among obstacles it senses with rangefinders.",
        epilog=ONCE_NOTE,
    )
    parser.add_argument("--version", action="version", version=f"apf-mj {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default: ``sys.argv[1:]``); return the exit code.

    From the first moment, SIGTERM and SIGHUP end the command as Ctrl-C does (a run finishes
    its recording first): exit 143 or 129, or 130 for Ctrl-C, with one line on stderr.
    """
    def command() -> int:
        args = build_parser().parse_args(_negative_values(sys.argv[1:] if argv is None
                                                          else list(argv)))
        return int(args.handler(args))

    return guarded(command)


def guarded(body: Callable[[], int | None], prog: str = "apf-mj") -> int:
    """``body()``'s exit code, or that of the error it raised, said in one line on stderr.

    The one place errors end, for ``apf-mj`` and for the scripts in ``benchmarks/`` alike
    (``prog`` names the program in the line): bad input 2, a failed write 3, a signal its
    code (see the module's docstring). A warning raised meanwhile is one line too,
    ``apf-mj: warning: ...``.
    """
    previous = stops.install(common.raise_interrupt)
    hook = stops.keep_swallowed()
    try:
        with warnings.catch_warnings():
            warnings.showwarning = functools.partial(_one_line, prog)
            return body() or 0  # a script's main() that returns nothing ended well
    except WriteFailed as exc:
        print(f"{prog}: error: {one_line(str(exc))}", file=sys.stderr)
        return common.EXIT_WRITE_FAILED
    except ApfMjError as exc:
        hint = "; --force replaces it" if isinstance(exc, OutputExists) else ""
        print(f"{prog}: error: {one_line(str(exc))}{hint}", file=sys.stderr)
        return common.EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:
        print(f"{prog}: {stops.words(str(exc))}", file=sys.stderr)
        return stops.exit_code(str(exc))
    except BrokenPipeError:
        # Whoever read the output stopped (``apf-mj info F | head -3``): stop quietly, as
        # Unix tools do, and keep Python from complaining when it flushes stdout at exit.
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return common.EXIT_BROKEN_PIPE
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:  # wherever a path is first looked at or made
            print(f"{prog}: error: {one_line(str(exc.filename))}: {TOO_LONG}", file=sys.stderr)
            return common.EXIT_BAD_INPUT
        if exc.errno not in FULL:
            raise
        # A write no command expected to fail (a library's file): one line all the same.
        where = f"{one_line(str(exc.filename))}: " if exc.filename else ""
        print(f"{prog}: error: {where}cannot be written ({write_reason(exc)})",
              file=sys.stderr)
        return common.EXIT_WRITE_FAILED
    finally:
        common.release_folders()  # the output folders this command claimed are free again
        stops.restore(previous)
        stops.restore_swallowed(hook)


def _one_line(prog: str, message: Warning | str, category: type[Warning], filename: str,
              lineno: int, file: TextIO | None = None, line: str | None = None) -> None:
    """A warning as one line, ``apf-mj: warning: ...``, not Python's two with a source line."""
    text = one_line(" ".join(str(message).split()).removeprefix("apf_mj: "))
    print(f"{prog}: warning: {text}", file=file if file is not None else sys.stderr)


_NEGATIVE = re.compile(r"-\.?\d")
"""A value that starts like a negative number: ``-1,0,0``, ``-.5,2``."""


def _negative_values(argv: list[str]) -> list[str]:
    """``--start -1,0,0`` as ``--start=-1,0,0``, so argparse does not take it for an option."""
    out: list[str] = []
    for i, arg in enumerate(argv):
        if out and out[-1] in POSE_OPTIONS and _NEGATIVE.match(arg) and argv[i - 1] == out[-1]:
            out[-1] = f"{out[-1]}={arg}"
        else:
            out.append(arg)
    return out
