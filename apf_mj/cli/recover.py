"""``apf-mj recover``: what a torn recording holds, rewritten as a valid, indexed file."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``recover`` and its arguments."""
    parser = commands.add_parser(
        "recover", help="rewrite what a torn recording holds as a valid, indexed file",
        description="Salvage every complete chunk of a (torn) MCAP recording and write it as "
                    "a valid, indexed MCAP file.")
    parser.set_defaults(handler=execute)
    parser.add_argument("source", type=Path, metavar="IN")
    parser.add_argument("target", type=Path, metavar="OUT")


def execute(args: argparse.Namespace) -> int:
    """Salvage ``IN`` into ``OUT`` and say what was found."""
    from apf_mj.record.reader import recover

    found = recover(args.source, args.target)
    state = "was complete" if found.complete else (
        f"was torn; salvaged {found.chunks} complete chunks")
    print(f"{args.target}: {len(found.messages)} messages on {len(found.channels)} topics "
          f"({args.source} {state})")
    return 0
