"""``apf-mj recover``: what a torn recording holds, rewritten as a valid, indexed file."""

from __future__ import annotations

import argparse

from apf_mj.cli import common
from apf_mj.errors import counted, one_line


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``recover`` and its arguments."""
    parser = commands.add_parser(
        "recover", help="rewrite what a torn recording holds as a valid, indexed file",
        description="Salvage every complete, CRC-valid chunk of a torn or damaged MCAP "
                    "recording (such as the OUT.mcap.partial a killed run leaves) and write "
                    "it as a valid, indexed MCAP file. A damaged chunk is skipped and reading "
                    "resumes at the next one.")
    parser.set_defaults(handler=execute)
    parser.add_argument("source", type=common.path, metavar="IN")
    parser.add_argument("target", type=common.file_path, metavar="OUT")
    common.add_force_option(parser, "OUT")


def execute(args: argparse.Namespace) -> int:
    """Salvage ``IN`` into ``OUT`` and say what was found."""
    from apf_mj.record.reader import orphans_dropped, recover
    from apf_mj.record.video import check_recording_name

    check_recording_name(args.target, "recovered file")
    found = recover(args.source, args.target, args.force)
    salvaged = counted(found.chunks, "complete chunk")
    state = "was complete" if found.complete else (
        f"was torn; salvaged {salvaged}" if not found.damaged else
        f"was damaged; salvaged {salvaged}, dropped {counted(found.chunks_dropped, 'chunk')} "
        f"and {counted(found.messages_dropped, 'message')}")
    if found.orphans:
        state += f"; {orphans_dropped(found.orphans)}"
    print(f"{one_line(str(args.target))}: {counted(len(found.messages), 'message')} on "
          f"{counted(len(found.channels), 'topic')} ({one_line(str(args.source))} {state})")
    return 0
