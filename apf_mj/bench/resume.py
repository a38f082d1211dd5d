"""A sweep's folder, and finishing a sweep there: its saved plan and its log of records.

Every record is appended to ``runs.jsonl`` in the output folder the moment it arrives, so a
sweep that is killed loses nothing finished; ``--resume DIR`` plans the same sweep again
(from ``DIR/sweep.json``) and runs only what ``runs.jsonl`` does not hold yet.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from apf_mj.bench.records import record_problem
from apf_mj.bench.sweep import Plan, SweepRun
from apf_mj.errors import InputError, ParameterError
from apf_mj.model.resources import not_a_file
from apf_mj.outputs import append_line, file_in_the_way, write_whole

PLAN_FILE = "sweep.json"
"""The sweep's plan in its output folder, enough to plan it again."""

LOG_FILE = "runs.jsonl"
"""Every finished run's record, one JSON object per line, in the order they finished."""


class ResultLog:
    """``runs.jsonl``: records appended and flushed one by one, read back on resume."""

    def __init__(self, path: Path) -> None:
        """Open (or create) the log at ``path``."""
        self.path = path

    def read(self) -> list[dict]:
        """The records so far; a torn last line (the sweep was killed writing it) is dropped.

        Raises:
            InputError: A line other than the last is not a record.
        """
        if not self.path.exists():
            return []
        if not (self.path.is_file() or self.path.is_dir()):  # a pipe would be read for ever
            raise InputError(f"{self.path}: {not_a_file(self.path)}")
        try:
            lines = self.path.read_text(encoding="utf-8").splitlines()
        except UnicodeDecodeError as exc:  # a sweep writes JSON in ASCII: this is no log
            raise InputError(f"{self.path}: not a sweep log (not UTF-8 text, byte "
                             f"{exc.start})") from None
        except OSError as exc:
            raise InputError(f"{self.path}: cannot be read ({exc.strerror})") from None
        records = []
        for number, line in enumerate(lines, 1):
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                if number == len(lines):
                    break
                raise InputError(f"{self.path}:{number}: not a run record") from None
            records.append(record)
        return records

    def rewrite(self, records: Sequence[dict]) -> None:
        """Replace the log's contents with ``records`` (drops a torn line).

        Raises:
            WriteFailed: The log cannot be written (a full disk); the old one stays.
        """
        write_whole(self.path, "".join(json.dumps(r) + "\n" for r in records), overwrite=True,
                    label="sweep log")

    def append(self, record: dict) -> None:
        """Add one record, on disk before returning.

        Raises:
            WriteFailed: The record cannot be written (a full disk); the log keeps every
                record before it, and no part of this one.
        """
        append_line(self.path, json.dumps(record), label="sweep log")


def save_plan(out: Path, plan: Plan) -> None:
    """Save ``plan`` in the folder ``out`` of a new sweep, for :func:`resume_plan`."""
    write_whole(out / PLAN_FILE, json.dumps(plan.to_dict(), indent=1), overwrite=True,
                label="sweep plan")


def pending(plan_runs: Sequence[SweepRun], log: ResultLog) -> tuple[list[dict], list[int]]:
    """The records already in ``log`` and the indices of the runs still to do.

    Raises:
        InputError: The log holds a line that is no record of a run of the plan (another
            sweep's, or one edited by hand), or a run twice.
    """
    ids = {run.run_id: i for i, run in enumerate(plan_runs)}
    done = log.read()
    seen: set[str] = set()
    for line, record in enumerate(done, 1):  # read() keeps every line but a torn last one
        run_id = record.get("run_id") if isinstance(record, dict) else None
        if not isinstance(run_id, str):
            raise InputError(f"{log.path}:{line}: not a run record (no run_id string)")
        if run_id not in ids:
            raise InputError(f"{log.path}: run {run_id!r} is not in this sweep's plan")
        _check_record(record, plan_runs[ids[run_id]], f"{log.path}:{line}")
        if run_id in seen:
            raise InputError(f"{log.path}: run {run_id!r} is there twice")
        seen.add(run_id)
    return done, [i for run, i in ids.items() if run not in seen]


def _check_record(record: dict, run: SweepRun, where: str) -> None:
    """Refuse a record of ``run`` whose fields a report could not use, or that is not its."""
    problem = record_problem(record)
    if problem is None:
        given = [(name, record.get(name)) for name, _ in run.params]
        if record.get("seed") != run.seed or given != list(run.params):
            problem = "its seed or parameters are not those of its run_id"
    if problem is not None:
        raise InputError(f"{where}: not a record of run {run.run_id!r} ({problem}); remove "
                         "the line to run it again")


def ordered(plan_runs: Sequence[SweepRun], records: Sequence[dict]) -> list[dict]:
    """``records`` in the plan's order, whatever order they finished in."""
    index = {run.run_id: i for i, run in enumerate(plan_runs)}
    return sorted(records, key=lambda r: index[r["run_id"]])


def resume_plan(out: Path, given: Plan | None = None) -> Plan:
    """The plan of the sweep in ``out``, to finish it.

    Args:
        out: The folder of an earlier sweep.
        given: A plan asked for again; it must be the one in ``out``.

    Raises:
        InputError: ``out`` holds no sweep, its plan is unreadable, or ``given`` differs.
    """
    if not out.is_dir():  # nothing there, or a file: no folder, let alone a sweep's
        above = file_in_the_way(out)
        raise InputError(f"{out}: no such folder" if above is None else
                         f"{out}: is a file, not a sweep's folder" if above == out else
                         f"{out}: {above} is a file, not a folder")
    plan_file = out / PLAN_FILE
    if not plan_file.is_file():
        instead = not_a_file(plan_file)
        raise InputError(f"{plan_file}: {instead}" if instead is not None else
                         f"{out}: no sweep there (no {PLAN_FILE})")
    try:
        plan = Plan.from_dict(json.loads(plan_file.read_text()))
        plan.check_values()
    except KeyError as exc:
        raise InputError(f"{plan_file}: not a sweep plan (no {exc} key)") from None
    except (ValueError, TypeError, ParameterError) as exc:
        raise InputError(f"{plan_file}: not a sweep plan ({exc})") from None
    if given is not None:
        difference = "" if [r.run_id for r in given.runs(out)] == \
            [r.run_id for r in plan.runs(out)] else "its runs"
        difference = difference or _difference(given, plan)
        if difference:
            raise InputError(f"{out}: the sweep given differs from the one there ({difference}); "
                             "give the folder alone to finish it")
    return plan


def _difference(given: Plan, planned: Plan) -> str:
    """What of the runs' own settings ``given`` has otherwise than ``planned``, or "".

    The runs' names (worlds, methods, grid, seeds) are alike; their settings, time limit and
    recording, which the names do not show, are compared here.
    """
    ours, theirs = given.to_dict(), planned.to_dict()
    base_given, base_planned = dict(given.base), dict(planned.base)
    for name in sorted(base_given.keys() | base_planned.keys()):
        if base_given.get(name) != base_planned.get(name):
            said = [f"{base[name]:g}" if name in base else "not set"
                    for base in (base_given, base_planned)]
            return f"setting {name} {said[0]} given, {said[1]} there"
    if ours["time_limit"] != theirs["time_limit"]:
        return f"time limit {ours['time_limit']:g} s given, {theirs['time_limit']:g} s there"
    if ours["record"] != theirs["record"]:
        return "recordings " + ("on given, off there" if ours["record"] else "off given, on there")
    return ""
