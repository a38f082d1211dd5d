"""A newcomer's frictions (issue 30, items 18-24): what the README and docs say holds."""

from __future__ import annotations

import json

import apf_mj
from apf_mj.cli.main import main

SHORT = apf_mj.RunConfig(time_limit=0.3)
"""Runs cut short: 15 updates of the empty world."""


def test_an_outcome_has_the_fields_of_run_json(tmp_path, capsys):
    assert main(["run", "--world", "empty", "--json", "--no-record", "--time-limit", "0.3"]) == 1
    printed = json.loads(capsys.readouterr().out)
    outcome = apf_mj.simulate(world="empty", config=SHORT)
    values = outcome.to_dict()
    assert list(values) == list(printed)
    for name in ("recording", "unfinished_recording", "world_file", "robot_file", "params",
                 "settings"):
        assert values[name] == printed[name], name
    assert list(outcome.start) == printed["start"] and list(outcome.goal) == printed["goal"]
    assert outcome.settings["eta"] == 2.0 and outcome.params["rho0"] == 0.5
    out = tmp_path / "run.mcap"
    recorded = apf_mj.simulate(world="empty", config=SHORT, record=out, settings={"eta": 1.5})
    assert recorded.recording == str(out) and recorded.settings["eta"] == 1.5


def test_a_batchs_outcomes_name_their_settings():
    outcomes = apf_mj.simulate_batch(["empty", "empty"], config=SHORT, threads=1,
                                     settings=[{"eta": 1.0}, None])
    assert [o.settings["eta"] for o in outcomes] == [1.0, 2.0]
    assert all(o.world_file.endswith("empty.xml") and o.goal == (5.0, 0.0) for o in outcomes)


def test_dir_of_the_package_shows_its_api():
    names = dir(apf_mj)
    assert {"simulate", "simulate_batch", "run_bench", "Outcome"} <= set(names)
    assert set(apf_mj.__all__) <= set(names)


def test_an_outcome_prints_rounded_and_keeps_every_digit(capsys):
    outcome = apf_mj.simulate(world="empty", config=SHORT)
    # 150 steps of 0.002 s add up to 0.30000000000000016: printed as 0.30 s, kept whole.
    assert outcome.sim_time != 0.3 and repr(outcome.sim_time) in repr(outcome)
    assert str(outcome) == ("timeout: empty with modified (rangefinder) in 0.30 s, path "
                            f"{outcome.path_length:.2f} m, min clearance n/a, final distance "
                            f"{outcome.final_distance:.3f} m - time limit 0.3 s")
    assert main(["run", "--world", "empty", "--json", "--no-record", "--time-limit", "0.3"]) == 1
    assert json.loads(capsys.readouterr().out)["sim_time"] == outcome.sim_time  # JSON exact


UNGUARDED = '''import apf_mj
print("start")
records = apf_mj.run_bench(["basic"], methods=["classic"], time_limit=0.1, jobs=2)
print(len(records))
'''


def test_run_bench_with_jobs_in_an_unguarded_script_is_refused_at_once(tmp_path):
    import subprocess
    import sys

    script = tmp_path / "bench_it.py"
    script.write_text(UNGUARDED)
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert done.returncode == 1 and done.stdout == "start\n"  # run once, by this process only
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("apf_mj.errors.InputError: run_bench(jobs=2): ")
    assert 'under if __name__ == "__main__":' in last and "bench_it.py" in last
    assert "BrokenProcessPool" not in done.stderr and "RuntimeError" not in done.stderr
    assert not (tmp_path / "logs").exists()  # and no world was generated or loaded


def test_the_guard_is_found_in_the_scripts_top_level_statement(tmp_path):
    from apf_mj.bench.guard import _guarded

    script = tmp_path / "s.py"
    script.write_text('import apf_mj\n\ndef main():\n    apf_mj.run_bench(jobs=2)\n\n'
                      'if __name__ == "__main__":\n    main()\nmain()\n'
                      'main() if __name__ == "__main__" else None\n')
    assert _guarded(script, 7) and _guarded(script, 9)
    assert not _guarded(script, 8) and not _guarded(script, 1)


def test_a_worker_that_imports_an_unguarded_script_ends_without_a_traceback(monkeypatch):
    import multiprocessing

    import pytest

    from apf_mj.bench.guard import check_main_guard

    # What a spawned worker is while it imports the main script again.
    monkeypatch.setattr(multiprocessing.current_process(), "_inheriting", True, raising=False)
    with pytest.raises(SystemExit):
        check_main_guard("jobs=2")


def _barn_folder(folder, indices):
    folder.mkdir()
    for i in indices:
        (folder / f"world_{i}.world").write_text("<sdf><world name='w'/></sdf>")
    return folder


def test_a_range_of_worlds_skips_the_absent_ones_and_a_listed_one_must_be_there(tmp_path):
    import pytest

    from apf_mj.bench.barn import parse_worlds, select_worlds
    from apf_mj.errors import InputError

    # The development set lacks every sixth world (the test set): 0, 6, 12, ...
    folder = _barn_folder(tmp_path / "worlds", [i for i in range(1, 20) if i % 6])
    chosen, skipped = select_worlds(folder, parse_worlds("1-13"))
    assert [i for i, _ in chosen] == [1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 13] and skipped == [6, 12]
    with pytest.raises(InputError, match="has no world_6.world"):
        select_worlds(folder, parse_worlds("1-5,6"))
    with pytest.raises(InputError, match="has no world_12.world"):
        select_worlds(folder, [1, 12])  # a plain list: every index is asked for by name
    with pytest.raises(InputError, match="none of the worlds selected"):
        select_worlds(folder, parse_worlds("30-40"))


def test_bench_barn_says_which_worlds_of_a_range_it_skips(tmp_path, capsys):
    folder = _barn_folder(tmp_path / "worlds", [1, 2, 4])
    # No path files: refused after the selection, before anything runs.
    assert main(["bench", "barn", str(folder), "--worlds", "1-4"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0] == (f"apf-mj: note: --worlds: skipped 1 index of its ranges with no world in "
                      f"{folder}: 3")
    assert "no path_files/path_1.npy" in err[1] and len(err) == 2
    assert main(["bench", "barn", str(folder), "--worlds", "1,3"]) == 2
    assert "--worlds" in (err := capsys.readouterr().err) and "no world_3.world" in err


def test_info_prints_the_start_and_the_params_rounded(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    # clutter's start faces 0.7854 rad, 0.7854000000000001 in floating point.
    assert main(["run", "--world", "clutter", "--time-limit", "0.1", "--out", str(out)]) == 1
    capsys.readouterr()
    assert main(["info", str(out)]) == 0
    shown = capsys.readouterr().out
    assert "start (-12, -12, 0.7854), goal (12, 12), params k=0.3, d=3, eta=2," in shown
    assert "0.7854000000000001" not in shown


def test_live_speed_without_live_is_refused(capsys):
    assert main(["run", "--world", "empty", "--no-record", "--live-speed", "4"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("apf-mj: error: --live-speed paces the live view; add --live, or drop "
                   "--live-speed")


def test_bench_without_matplotlib_says_once_that_it_draws_nothing(tmp_path, capsys,
                                                                   monkeypatch):
    from apf_mj.bench import plots
    from apf_mj.model.resources import builtin_worlds

    monkeypatch.setattr(plots, "available", lambda: False)  # as without the plot extra
    out = tmp_path / "out"
    world = str(builtin_worlds()["empty"])
    assert main(["bench", "--suite", world, "--methods", "classic", "--jobs", "1",
                 "--time-limit", "0.1", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count("apf-mj: note: no pictures: they need matplotlib") == 1
    assert (out / "report.md").is_file() and not list(out.glob("*.png"))
    assert main(["bench", "--suite", world, "--methods", "classic", "--jobs", "1",
                 "--time-limit", "0.1", "--out", str(tmp_path / "quiet"), "--no-plots"]) == 0
    assert "no pictures" not in capsys.readouterr().err


def test_generating_suite_worlds_says_so_when_stderr_is_no_terminal(tmp_path, capsys):
    from apf_mj.model.indoor_suite import materialise

    folder = tmp_path / "suite"
    files = materialise([0, 1], folder, "indoor")
    err = capsys.readouterr().err.splitlines()  # captured: no terminal
    assert err == [f"apf-mj: generating 2 indoor worlds into {folder} (once)",
                   "apf-mj: generated 2 of 2 indoor worlds"]
    assert all(f.is_file() for f in files)
    materialise([0, 1], folder, "indoor")
    assert capsys.readouterr().err == ""  # kept: nothing to generate, nothing said


def test_the_barn_worlds_source_is_documented_and_named_where_a_test_skips():
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    page = (root / "docs" / "barn.md").read_text()
    for needed in ("github.com/Daffan/the-barn-challenge", "jackal_helper/worlds/BARN",
                   "sparse-checkout set jackal_helper/worlds/BARN",
                   "apf-mj bench barn the-barn-challenge/jackal_helper/worlds/BARN"):
        assert needed in page, needed
    assert "/work/" not in page and "../shared/barn/barn-dev-250.tar.xz`\nunpacked" not in page
    skip = (root / "tests" / "test_barn.py").read_text()
    assert "github.com/Daffan/the-barn-challenge, folder jackal_helper/worlds/BARN" in skip


def test_a_package_run_with_dash_m_needs_no_guard(tmp_path):
    # Workers do not import a package's __main__ again: python -m apf_mj bench is fine.
    import subprocess
    import sys

    package = tmp_path / "bench_pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "__main__.py").write_text(
        "import apf_mj\nfrom apf_mj.bench.guard import check_main_guard\n"
        "check_main_guard('jobs=2')\nprint('allowed')\n")
    done = subprocess.run([sys.executable, "-m", "bench_pkg"], capture_output=True, text=True,
                          cwd=tmp_path, timeout=60)
    assert done.returncode == 0 and done.stdout == "allowed\n", done.stderr
