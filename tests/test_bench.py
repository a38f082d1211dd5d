"""``apf-mj bench`` and ``apf-mj world random`` end to end."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from apf_mj.cli.main import main
from apf_mj.model.floorplan import floor_plan, shortest_path_length
from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.world import load_scenario


@pytest.fixture(scope="module")
def tiny_suite(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("suite")
    for name in ("empty", "gnron"):
        shutil.copy(builtin_worlds()[name], folder / f"{name}.xml")
    return folder


def bench(tmp: Path, suite: Path, name: str, *extra: str) -> tuple[Path, dict]:
    out = tmp / name
    jobs = [] if "--jobs" in extra else ["--jobs", "2"]  # an option is given once
    code = main(["bench", "--suite", str(suite), "--methods", "classic,escape", *jobs,
                 "--out", str(out), "--json", *extra])
    assert code == 0
    return out, json.loads((out / "runs.json").read_text())


def test_bench_runs_every_world_and_method_and_writes_the_report(tmp_path, tiny_suite, capsys):
    out, result = bench(tmp_path, tiny_suite, "a")
    printed = json.loads(capsys.readouterr().out)
    assert printed["out"] == str(out)
    runs = result["runs"]
    assert {(r["world"], r["method"]) for r in runs} == {
        (w, m) for w in ("empty", "gnron") for m in ("classic", "escape")}
    by = {(r["world"], r["method"]): r for r in runs}
    assert by["gnron", "classic"]["status"] == "stuck"
    assert by["gnron", "classic"]["diagnosis"] in ("local minimum", "oscillation")
    assert by["gnron", "escape"]["status"] == "reached"
    assert by["empty", "escape"]["path_ratio"] == pytest.approx(1.0, abs=0.03)
    assert by["gnron", "escape"]["shortest_path"] > 6.9
    summary = result["summary"]
    assert summary["escape"]["success_rate"] == 1.0
    assert summary["classic"]["success_rate"] == 0.5
    assert summary["classic"]["collisions"] == 0
    with (out / "runs.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and {"path_ratio", "min_clearance", "yaw_reversals"} <= rows[0].keys()
    report = (out / "report.md").read_text()
    assert "## Per method" in report and "| gnron | classic | stuck |" in report
    assert "## Runs that did not reach the goal" in report


def test_bench_pictures_when_matplotlib_is_installed(tmp_path, tiny_suite):
    pytest.importorskip("matplotlib", reason="pictures need the plot extra (matplotlib)")
    out, _ = bench(tmp_path, tiny_suite, "pics")
    for name in ("summary.png", "world_empty.png", "world_gnron.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "![gnron](world_gnron.png)" in (out / "report.md").read_text()


def _stable(result):
    return [{k: v for k, v in r.items() if k not in ("wall_time", "realtime_factor")}
            for r in result["runs"]]


# That a run gives the same outcome twice, and the same sensing at every step, is checked in
# tests/test_sim.py on whole runs; at the bench's level, short runs show the wiring.
SHORT = ("--no-plots", "--time-limit", "3")


def test_bench_gives_the_same_numbers_in_plan_order_from_any_number_of_workers(tmp_path,
                                                                             tiny_suite):
    _, inline = bench(tmp_path, tiny_suite, "one", *SHORT, "--jobs", "1")
    _, pooled = bench(tmp_path, tiny_suite, "two", *SHORT)  # two worker processes
    assert [(r["world"], r["method"]) for r in pooled["runs"]] == [
        ("empty", "classic"), ("empty", "escape"), ("gnron", "classic"), ("gnron", "escape")]
    assert {r["status"] for r in pooled["runs"]} == {"timeout"}  # real runs, no error records
    assert _stable(inline) == _stable(pooled)


def test_sense_every_step_reaches_every_run_and_changes_no_record(tmp_path, tiny_suite,
                                                                  monkeypatch):
    from apf_mj.bench import jobs as suite

    seen, real = [], suite.run

    def spy(scenario, controller, config, *args, **kwargs):
        seen.append(config.sense_every_step)
        return real(scenario, controller, config, *args, **kwargs)

    monkeypatch.setattr(suite, "run", spy)  # --jobs 1 runs in this process
    _, at_updates = bench(tmp_path, tiny_suite, "updates", *SHORT, "--jobs", "1")
    _, every_step = bench(tmp_path, tiny_suite, "every", *SHORT, "--jobs", "1",
                          "--sense-every-step")
    assert seen == [False] * 4 + [True] * 4
    assert {r["status"] for r in every_step["runs"]} == {"timeout"}
    assert _stable(at_updates) == _stable(every_step)


def test_paper_table_in_the_report(tmp_path):
    out = tmp_path / "paper"
    assert main(["bench", "--suite", "paper_env2", "--methods", "classic,modified",
                 "--jobs", "2", "--out", str(out), "--no-plots"]) == 0
    report = (out / "report.md").read_text()
    assert "existing (classic) vs proposed (modified)" in report
    assert "| paper_env2 | modified | 160 | 320 | reached |" in report


@pytest.mark.parametrize("args, message", [
    (["--suite", "nowhere"], "--suite nowhere: not a suite"),
    (["--methods", "classic,vortex"], "unknown method 'vortex'"),
    (["--jobs", "0"], "expected at least 1"),
    (["--set", "lookahead=-1"], "--set: parameter lookahead must be > 0"),
])
def test_bench_bad_input(args, message, capsys, tmp_path):
    assert main(["bench", "--out", str(tmp_path / "x"), *args]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_bench_refuses_a_non_empty_output_folder(tmp_path, tiny_suite, capsys):
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "old.txt").write_text("keep me")
    assert main(["bench", "--suite", str(tiny_suite), "--out", str(tmp_path / "used")]) == 2
    assert "folder is not empty" in capsys.readouterr().err


def test_random_world_is_reproducible_and_has_a_free_path(tmp_path, capsys):
    a, b = tmp_path / "a.xml", tmp_path / "b.xml"
    assert main(["world", "random", "--seed", "7", "--density", "0.15", "-o", str(a)]) == 0
    assert main(["world", "random", "--seed", "7", "--density", "0.15", "-o", str(b)]) == 0
    assert a.read_text() == b.read_text()
    assert "free path" in capsys.readouterr().out
    scenario = load_scenario(a, default_robot())
    kinds = {o.kind for o in scenario.obstacles}
    assert kinds == {"box", "cylinder"}
    covered = sum(4 * o.size[0] * o.size[1] if o.kind == "box" else 3.14159 * o.size[0] ** 2
                  for o in scenario.obstacles)
    assert covered >= 0.15 * 20 * 20
    occupied, origin = floor_plan(scenario.obstacles, [-10, -10], [10, 10], 0.05, [0.5])
    length = shortest_path_length(occupied, origin, 0.05, scenario.start.xy, scenario.goal, 0.25)
    assert length < 40.0


def test_random_worlds_in_a_folder(tmp_path, capsys):
    out = tmp_path / "many"
    assert main(["world", "random", "--seed", "3", "--count", "3", "-o", str(out)]) == 0
    files = sorted(p.name for p in out.iterdir())
    assert files == ["random_3.xml", "random_4.xml", "random_5.xml"]
    assert (out / "random_3.xml").read_text() != (out / "random_4.xml").read_text()


def test_random_world_bad_input(tmp_path, capsys):
    assert main(["world", "random", "--density", "0.9", "-o", str(tmp_path / "w.xml")]) == 2
    assert "--density: obstacle density must be from 0 to" in capsys.readouterr().err
    assert main(["world", "random", "-o", str(tmp_path / "no" / "w.xml")]) == 2
    assert "does not exist" in capsys.readouterr().err
