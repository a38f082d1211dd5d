"""Hostile input, round ten: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import json

import pytest
from conftest import one_error

from apf_mj.bench.records import WALL_CLOCK, RunRecord
from apf_mj.cli import main

RECORD = RunRecord(status="timeout", reached=False, sim_time=0.1, iterations=6,
                   path_length=0.02, min_clearance=None, final_distance=4.98, wall_time=0.0,
                   realtime_factor=None, world="empty", method="classic",
                   perception="rangefinder", detail="time limit 0.1 s", start=[0.0, 0.0, 0.0])


def _sweep_folder(tmp_path, lines: list[str] | bytes):
    """A sweep of one run in ``tmp_path`` (its plan), with ``lines`` as its log."""
    from apf_mj.bench.sweep import Grid, Plan
    from apf_mj.model.resources import builtin_worlds, robot_path

    plan = Plan((builtin_worlds()["empty"],), robot_path("diffbot"), ("classic",),
                Grid((("eta", (1.0,)),)), time_limit=0.1)
    (tmp_path / "sweep.json").write_text(json.dumps(plan.to_dict()))
    log = tmp_path / "runs.jsonl"
    log.write_bytes(lines if isinstance(lines, bytes) else "".join(f"{x}\n" for x in lines)
                    .encode())
    return log


def _line(**change) -> str:
    values = {k: v for k, v in RECORD.to_dict().items() if k not in ("trail", *WALL_CLOCK)}
    values.update(run_id="empty|classic|eta=1|seed=0", seed=0, eta=1.0)
    values.update(change)
    return json.dumps({k: v for k, v in values.items() if v is not ...})


@pytest.mark.parametrize(("lines", "said"), [
    # Before, each one: a traceback (AttributeError, KeyError, TypeError) once the log was read
    # or the report written from it, exit 1.
    (["[1, 2]", _line()], ":1: not a run record (no run_id string)"),
    ([_line(run_id=[1])], ":1: not a run record (no run_id string)"),
    ([_line(method=...)], ":1: not a record of run 'empty|classic|eta=1|seed=0' (no method)"),
    ([_line(status=5)], ":1: not a record of run 'empty|classic|eta=1|seed=0' (status is 5, "
                        "not a str)"),
    ([_line(world=None)], ":1: not a record of run 'empty|classic|eta=1|seed=0' (world is "
                          "None, not a str)"),
    ([_line(sim_time="x")], ":1: not a record of run 'empty|classic|eta=1|seed=0' (sim_time "
                            "is 'x', not a float)"),
    ([_line(start=["a"])], ":1: not a record of run 'empty|classic|eta=1|seed=0' (start is "
                           "['a'], not a list[float] or null)"),
    # Before: resumed as if run with eta=1, and reported with the edited value.
    ([_line(eta=2.0)], ":1: not a record of run 'empty|classic|eta=1|seed=0' (its seed or "
                       "parameters are not those of its run_id)"),
    # Before: UnicodeDecodeError.
    (b"\xff\xfe{}\n", ": not a sweep log (not UTF-8 text, byte 0)"),
])
def test_a_sweep_log_edited_wrong_is_refused_naming_its_line(tmp_path, capsys, lines, said):
    log = _sweep_folder(tmp_path, lines)
    before = log.read_bytes()
    assert main(["sweep", "--resume", str(tmp_path), "--jobs", "1", "--no-plots"]) == 2
    line = one_error(capsys)
    assert line.startswith(f"apf-mj: error: {log}{said}"), line
    assert log.read_bytes() == before  # not rewritten: the user can mend it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs.jsonl", "sweep.json"]


def test_a_sweep_log_that_is_a_folder_is_one_line(tmp_path, capsys):
    # Before: IsADirectoryError, a traceback.
    log = _sweep_folder(tmp_path, [])
    log.unlink()
    log.mkdir()
    assert main(["sweep", "--resume", str(tmp_path), "--jobs", "1", "--no-plots"]) == 2
    assert one_error(capsys) == f"apf-mj: error: {log}: cannot be read (Is a directory)"


def test_a_whole_sweep_log_resumes_to_its_report(tmp_path, capsys):
    # The check passes what a sweep writes, and a torn last line is still dropped.
    _sweep_folder(tmp_path, [_line(), '{"status": "tim'])
    assert main(["sweep", "--resume", str(tmp_path), "--jobs", "1", "--no-plots",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["meta"]["runs_this_time"] == 0
