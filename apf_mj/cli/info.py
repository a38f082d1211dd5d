"""``apf-mj info``: what a recording holds: duration, topics, scenario, outcome."""

from __future__ import annotations

import argparse
import json

from apf_mj.cli import common
from apf_mj.errors import counted, one_line

FLEET_STATE = "apf_mj.FleetState"
"""The schema of each robot's state in a recording of several robots."""


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``info`` and its options."""
    parser = commands.add_parser(
        "info", help="summarise a recording: duration, topics, scenario, outcome",
        description="Summarise an MCAP recording. Every chunk is read and its CRC checked: "
                    "a torn file (the run was killed) or a damaged one is salvaged chunk by "
                    "chunk, and the summary says so and what was lost.")
    parser.set_defaults(handler=execute)
    parser.add_argument("file", type=common.path, metavar="FILE.mcap")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def execute(args: argparse.Namespace) -> int:
    """Print the summary of the recording."""
    from apf_mj.record.reader import read_info

    info = read_info(args.file)
    if args.json:
        print(json.dumps(info.to_dict()))
        return 0
    state = "complete" if info.complete else (
        f"{'DAMAGED' if info.damage else 'TORN'}: salvaged "
        f"{counted(info.salvaged_chunks, 'complete chunk')}; {info.reason}")
    lines = [f"{one_line(str(info.path))}: {state}",
             f"  duration  {info.duration:.2f} s ({info.start:.3f} to {info.end:.3f} s sim time)",
             "  topics"]
    for t in info.topics:
        rate = (f"{(t.count - 1) / info.duration:7.1f} Hz" if info.duration > 0 and t.count > 1
                else "       -")
        lines.append(f"    {one_line(t.topic):<18} {one_line(t.schema):<26} {t.count:7d} msgs "
                     f"{rate}")
    sc = info.scenario
    if sc:
        lines.append(f"  scenario  world {_short(sc.get('world'))} "
                     f"({_short(sc.get('world_file'))}), method {_short(sc.get('method'))}, "
                     f"perception {_short(sc.get('perception'))}")
        lines.append(f"            start {_short(sc.get('start'))}, goal "
                     f"{_short(sc.get('goal'))}, params {_short(sc.get('params'))}")
        lines.append(f"            apf-mj {_short(sc.get('apf_mj_version'))}, "
                     f"mujoco {_short(sc.get('mujoco_version'))}")
    else:
        lines.append("  scenario  none recorded")
    oc = info.outcome
    if oc:
        lines.append(f"  outcome   {_short(oc.get('status'))} after "
                     f"{_fixed(oc.get('sim_time', 0), 2)} s, {_short(oc.get('iterations'))} "
                     f"updates, path {_fixed(oc.get('path_length', 0), 2)} m, final distance "
                     f"{_fixed(oc.get('final_distance', 0), 3)} m")
    elif any(t.schema == FLEET_STATE for t in info.topics):
        # A recording of several robots keeps no outcome record; it is not torn for that.
        lines.append("  outcome   none recorded (a recording of several robots has none; "
                     "'apf-mj run' printed each robot's)")
    elif info.complete and not sc:  # closed properly, by something other than a run
        lines.append("  outcome   none recorded (no scenario either: not a recording of "
                     "apf-mj run?)")
    else:
        lines.append("  outcome   none recorded (the run did not finish the file)")
    print("\n".join(lines))
    return 0


def _fixed(value: object, digits: int) -> str:
    """A recorded number with ``digits`` decimals; anything else as :func:`_short` says it."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{value:.{digits}f}"
    return _short(value)


def _short(value: object) -> str:
    """A metadata value for reading, rounded: 0.7854, not 0.7854000000000001.

    Numbers to 6 significant digits, lists as ``(x, y)``, tables as ``name=value``; anything
    else as it is, on one line, a control character in it escaped
    (:func:`~apf_mj.errors.one_line`): a file's text never moves the terminal's cursor.
    """
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except (ValueError, RecursionError):  # not JSON, 5000 digits, nested too deeply
            return one_line(value)
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return "(" + ", ".join(_short(v) for v in value) + ")"
    if isinstance(value, dict):
        return ", ".join(f"{one_line(str(k))}={_short(v)}" for k, v in value.items())
    return one_line(str(value))
