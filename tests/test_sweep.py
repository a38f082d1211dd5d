"""``apf-mj sweep``: the plan, the local and Ray executors, the outputs and resuming."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from apf_mj.bench.resume import LOG_FILE, ResultLog
from apf_mj.bench.sweep import Grid
from apf_mj.cli.main import main
from apf_mj.errors import InputError

# Two quick worlds (about 9 and 12 s simulated each), four parameter sets, one method.
TINY = ["--suite", "empty", "--suite", "gnron", "--methods", "modified",
        "--grid", "eta=1,3", "--grid", "rho0=0.3,0.5", "--no-plots"]


def _records(folder: Path) -> list[dict]:
    return [json.loads(line) for line in (folder / LOG_FILE).read_text().splitlines()]


def _canonical(records: list[dict]) -> list[str]:
    return sorted(json.dumps(r, sort_keys=True) for r in records)


def test_a_local_sweep_runs_every_combination_and_writes_the_tables(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert main(["sweep", *TINY, "--seeds", "2", "--jobs", "2", "--out", str(out),
                 "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    records = _records(out)
    assert len(records) == 2 * 4 * 2  # worlds x parameter sets x seeds
    assert len({r["run_id"] for r in records}) == len(records)
    assert {(r["eta"], r["rho0"]) for r in records} == {(1, .3), (1, .5), (3, .3), (3, .5)}
    assert not any("wall_time" in r or "trail" in r for r in records)
    # Seed 1 starts elsewhere than seed 0, the same way in every parameter set.
    starts = {(r["world"], r["seed"]): tuple(r["start"]) for r in records}
    assert starts[("empty", 0)] != starts[("empty", 1)]
    assert len({tuple(r["start"]) for r in records if r["world"] == "empty"}) == 2
    table = printed["pairs"][0]
    assert (table["rows"], table["columns"]) == ("eta", "rho0")
    cell = [r for r in records if r["eta"] == 1 and r["rho0"] == 0.3]
    assert table["success"][0][0] == sum(r["reached"] for r in cell) / len(cell)
    assert table["runs"] == [[4, 4], [4, 4]]
    report = (out / "report.md").read_text()
    assert "### modified: eta x rho0" in report and "| eta | rho0=0.3 | rho0=0.5 |" in report
    header = (out / "runs.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["run_id", "eta", "rho0", "seed"]


def test_a_sweep_draws_a_heat_map_per_pair(tmp_path):
    pytest.importorskip("matplotlib", reason="heat maps need the plot extra (matplotlib)")
    out = tmp_path / "sweep"
    args = [a for a in TINY if a != "--no-plots"]
    assert main(["sweep", *args, "--grid", "k=0.3", "--jobs", "2", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.glob("heatmap_*.png")) == [
        "heatmap_eta_k.png", "heatmap_eta_rho0.png", "heatmap_rho0_k.png"]


def test_recording_is_off_unless_asked_and_then_one_file_per_run(tmp_path):
    plain = tmp_path / "plain"
    assert main(["sweep", "--suite", "empty", "--methods", "modified", "--grid", "eta=1,2",
                 "--no-plots", "--jobs", "1", "--out", str(plain)]) == 0
    assert not list(plain.rglob("*.mcap"))
    recorded = tmp_path / "recorded"
    assert main(["sweep", "--suite", "empty", "--methods", "modified", "--grid", "eta=1,2",
                 "--no-plots", "--jobs", "2", "--record", "--out", str(recorded)]) == 0
    files = sorted((recorded / "recordings").glob("*.mcap"))
    assert len(files) == 2
    assert {r["recording"] for r in _records(recorded)} == {str(f) for f in files}


@pytest.mark.parametrize(("args", "message"), [
    (["--grid", "eta"], "--grid 'eta': expected NAME=V1,V2,..."),
    (["--grid", "speed=1,2"], "--grid 'speed=1,2': unknown parameter 'speed'"),
    (["--grid", "eta=1,x"], "--grid 'eta=1,x': values must be numbers"),
    (["--grid", "eta=1,-2"], "--grid 'eta=1,-2': parameter eta must be > 0, got -2.0"),
    (["--grid", "eta=1", "--grid", "eta=2"], "--grid 'eta=2': eta is swept twice"),
    ([], "sweep: give at least one --grid NAME=V1,V2,..."),
    (["--grid", "eta=1", "--address", "auto"], "--address goes with --executor ray"),
    (["--grid", "eta=1", "--suite", "nowhere"], "--suite nowhere: not a suite"),
])
def test_sweep_bad_input(args, message, capsys, tmp_path):
    assert main(["sweep", "--out", str(tmp_path / "x"), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("apf-mj: error: ") and message in err and "Traceback" not in err


def test_resume_refuses_a_folder_without_a_sweep_and_a_different_sweep(tmp_path, capsys):
    assert main(["sweep", "--resume", str(tmp_path)]) == 2
    assert "no sweep there" in capsys.readouterr().err
    out = tmp_path / "sweep"
    assert main(["sweep", "--suite", "empty", "--methods", "modified", "--grid", "eta=1",
                 "--no-plots", "--jobs", "1", "--out", str(out)]) == 0
    assert main(["sweep", "--suite", "empty", "--methods", "modified", "--grid", "eta=2",
                 "--resume", str(out)]) == 2
    assert "differs from the one there" in capsys.readouterr().err


def test_a_killed_sweep_resumes_with_no_run_twice_and_none_missing(tmp_path):
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "apf_mj", "sweep", *TINY, "--grid", "k=0.3,0.4",
               "--jobs", "1", "--out", str(out)]
    child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    log = out / LOG_FILE
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and child.poll() is None:
        if log.exists() and len(log.read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    before = _records(out)
    assert 3 <= len(before) < 16, "the sweep should be killed part-way"
    with log.open("a") as f:
        f.write('{"status": "reach')  # as if killed in the middle of writing a record
    resumed = subprocess.run([sys.executable, "-m", "apf_mj", "sweep", "--resume", str(out),
                              "--json", "--no-plots"], capture_output=True, text=True,
                             timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    result = json.loads(resumed.stdout)
    after = _records(out)
    assert len(after) == 16 and len({r["run_id"] for r in after}) == 16
    assert result["meta"]["runs_this_time"] == 16 - len(before)
    assert _canonical(after[:len(before)]) == _canonical(before)  # nothing finished redone


def test_a_torn_last_line_is_dropped_and_a_torn_middle_is_an_error(tmp_path):
    log = ResultLog(tmp_path / LOG_FILE)
    log.append({"run_id": "a"})
    (tmp_path / LOG_FILE).open("a").write('{"run_id": "b"')
    assert log.read() == [{"run_id": "a"}]
    (tmp_path / LOG_FILE).open("a").write('\n{"run_id": "c"}\n')
    with pytest.raises(InputError, match=r"runs.jsonl:2: not a run record"):
        log.read()


def test_grid_points_cover_every_combination_last_axis_fastest():
    grid = Grid.parse(["eta=1,2", "rho0=0.3,0.4,0.5"])
    assert grid.names == ("eta", "rho0")
    assert [tuple(p.values()) for p in grid.points()][:4] == [
        (1, .3), (1, .4), (1, .5), (2, .3)]
    assert len(grid.points()) == 6


def test_ray_missing_is_a_clear_error_naming_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now fails
    assert main(["sweep", "--suite", "empty", "--methods", "modified", "--grid", "eta=1",
                 "--executor", "ray", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "pip install 'apf-mj[ray]'" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()  # refused before any output


def test_an_unreachable_cluster_is_a_clear_error_and_no_output(tmp_path, capsys):
    pytest.importorskip("ray", reason="the Ray executor needs the ray extra")
    out = tmp_path / "x"
    assert main(["sweep", "--suite", "empty", "--methods", "modified", "--grid", "eta=1",
                 "--executor", "ray", "--address", "127.0.0.1:1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Ray address 127.0.0.1:1: no Ray cluster answers there" in err
    assert not out.exists()
    assert main(["sweep", "--grid", "eta=1", "--executor", "ray", "--address", "nowhere",
                 "--out", str(out)]) == 2
    assert "expected auto, HOST:PORT or ray://HOST:PORT" in capsys.readouterr().err


# Short runs whose records all differ (speed and start change where a run ends), so a record
# given to the wrong run shows. Whole runs agree batched and alone in
# tests/test_batch.py; here the executors and batching only have to keep each record's run.
SHORT = ["--suite", "empty", "--suite", "gnron", "--methods", "modified",
         "--grid", "cruise_speed=0.3,0.6", "--seeds", "2", "--time-limit", "3", "--no-plots"]


def test_ray_and_local_give_identical_records(tmp_path):
    pytest.importorskip("ray", reason="the Ray executor needs the ray extra")
    local, remote = tmp_path / "local", tmp_path / "ray"
    assert main(["sweep", *SHORT, "--jobs", "1", "--out", str(local)]) == 0
    assert main(["sweep", *SHORT, "--jobs", "2", "--executor", "ray", "--out", str(remote)]) == 0
    assert len({r["final_distance"] for r in _records(local)}) == 8
    assert len(_records(local)) == 8
    assert _canonical(_records(local)) == _canonical(_records(remote))
    # The outputs are in plan order, whichever order the runs finished in.
    assert (local / "runs.csv").read_text() == (remote / "runs.csv").read_text()


def test_batched_sweeps_give_the_records_of_unbatched_ones(tmp_path):
    alone, batched = tmp_path / "alone", tmp_path / "batched"
    args = ["modified,escape" if a == "modified" else a for a in SHORT]  # --methods once
    assert main(["sweep", *args, "--jobs", "1", "--out", str(alone)]) == 0
    assert main(["sweep", *args, "--jobs", "2", "--batch", "3", "--out", str(batched)]) == 0
    assert len(_records(alone)) == 16
    assert len({(r["method"], r["final_distance"]) for r in _records(alone)}) == 16
    assert _canonical(_records(alone)) == _canonical(_records(batched))


def test_tasks_batch_field_runs_and_leave_escape_alone(tmp_path):
    from apf_mj.bench.executors import tasks
    from apf_mj.bench.sweep import Plan
    from apf_mj.model.resources import default_robot

    plan = Plan((Path(__file__).parent.parent / "models/worlds/empty.xml",), default_robot(),
                ("modified", "escape"), Grid.parse(["eta=1,2,3"]))
    runs = plan.runs(tmp_path)
    units = tasks(runs, range(len(runs)), batch=2)
    methods = [[runs[i].job.method for i in unit] for unit in units]
    assert sorted(methods) == sorted([["modified", "modified"], ["modified"], ["escape"],
                                      ["escape"], ["escape"]])
    assert sorted(i for unit in units for i in unit) == list(range(6))


def test_a_folder_another_command_writes_is_refused_to_a_second(tmp_path, capsys):
    # Two bench --out D at once both ran into one folder; two sweep --resume D wrote 7 lines
    # for 4 records. The second is refused while the first holds the folder.
    from apf_mj.cli import common

    out = tmp_path / "sweep"
    assert main(["sweep", "--suite", "empty", "--methods", "modified", "--grid", "eta=1",
                 "--no-plots", "--jobs", "1", "--out", str(out)]) == 0
    assert not (out / common.FOLDER_CLAIM).exists()  # given up when the command ended
    common.claim_folder(out, "--resume")  # as another sweep resuming it holds it
    try:
        assert main(["sweep", "--resume", str(out)]) == 2
        assert "another command is writing it now" in capsys.readouterr().err
        busy = tmp_path / "bench"
        busy.mkdir()
        common.claim_folder(busy, "--out")
        assert main(["bench", "--suite", "empty", "--methods", "modified", "--no-plots",
                     "--out", str(busy)]) == 2
        assert "another command is writing it now" in capsys.readouterr().err
    finally:
        common.release_folders()
    assert sorted(p.name for p in busy.iterdir()) == []


def test_grid_values_that_share_six_digits_give_their_runs_two_names(tmp_path):
    from apf_mj.bench.sweep import Plan
    from apf_mj.model.resources import default_robot

    # Before: both tags read noise_seed=1e+06, so the two points' runs had one id.
    plan = Plan((Path(__file__).parent.parent / "models/worlds/empty.xml",), default_robot(),
                ("modified",), Grid.parse(["noise_seed=1000001,1000002", "eta=1.5"]))
    ids = [run.run_id for run in plan.runs(tmp_path)]
    assert len(set(ids)) == 2
    assert any("noise_seed=1000001|eta=1.5" in i for i in ids)
