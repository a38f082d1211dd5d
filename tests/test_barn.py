"""The BARN protocol: scores on known numbers, and a run on two real worlds when present."""

from __future__ import annotations

import json
import os
import shutil
import tarfile
from pathlib import Path

import numpy as np
import pytest

from apf_mj.bench import barn
from apf_mj.cli.main import main

SHARED = Path(__file__).resolve().parents[2] / "shared" / "barn" / "barn-dev-250.tar.xz"
"""The development set beside the checkout; ``APF_MJ_BARN`` may name a BARN folder instead."""
SOURCE = ("github.com/Daffan/the-barn-challenge, folder jackal_helper/worlds/BARN (docs/barn.md: "
          "Getting the BARN worlds)")
"""Where the BARN worlds come from, for the skip message."""


def test_score_formula_on_known_numbers():
    t_opt = 6.0
    assert barn.score(True, 10.0, t_opt) == pytest.approx(0.5)  # faster than 2 T_opt: capped
    assert barn.score(True, 24.0, t_opt) == pytest.approx(0.25)
    assert barn.score(True, 90.0, t_opt) == pytest.approx(1 / 8)  # slower than 8 T_opt: floored
    assert barn.score(False, 10.0, t_opt) == 0.0


def test_optimal_time_from_path_cells():
    # Two cells straight up the middle column, 0.15 m apart.
    cells = np.array([[14, 0], [14, 1]])
    xy = barn.cell_to_xy(cells)
    np.testing.assert_allclose(xy, [[-2.325, 5.175], [-2.325, 5.325]])
    length = (np.hypot(-2.325 + 2.25, 5.175 - 3.0) + 0.15
              + np.hypot(-2.25 + 2.325, 13.0 - 5.325))
    assert barn.optimal_time(cells) == pytest.approx(length / 2.0)


def test_world_selection_parsing():
    assert barn.parse_selection("0,6,12") == [0, 6, 12]
    assert barn.parse_selection("1-3,7") == [1, 2, 3, 7]
    with pytest.raises(ValueError):
        barn.parse_selection("a-b")


def test_missing_folder_and_path_files(tmp_path, capsys):
    assert main(["bench", "barn", str(tmp_path / "none")]) == 2
    assert "no such folder" in capsys.readouterr().err
    (tmp_path / "worlds").mkdir()
    (tmp_path / "worlds" / "world_3.world").write_text("<sdf><world name='w'/></sdf>")
    assert main(["bench", "barn", str(tmp_path / "worlds")]) == 2
    assert "no path_files/path_3.npy" in capsys.readouterr().err


@pytest.fixture(scope="module")
def barn_data(tmp_path_factory) -> Path:
    given = os.environ.get("APF_MJ_BARN")
    if given:
        # A folder of BARN worlds, such as the challenge's: worlds 1 and 2 and their paths.
        folder = tmp_path_factory.mktemp("barn")
        (folder / "worlds" / "path_files").mkdir(parents=True)
        for i in (1, 2):
            shutil.copy(Path(given) / f"world_{i}.world", folder / "worlds")
            shutil.copy(barn.path_file(Path(given), i), folder / "worlds" / "path_files")
        return folder
    if not SHARED.is_file():
        pytest.skip(f"no BARN worlds: none at {SHARED}, and APF_MJ_BARN names no folder of "
                    f"them; they come from {SOURCE}")
    folder = tmp_path_factory.mktemp("barn")
    with tarfile.open(SHARED) as archive:
        members = [m for m in archive.getmembers()
                   if Path(m.name).name in ("world_1.world", "world_2.world", "path_1.npy",
                                            "path_2.npy")]
        archive.extractall(folder, members=members, filter="data")
    return folder


def test_barn_run_on_two_worlds(barn_data, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["bench", "barn", str(barn_data / "worlds"), "--worlds", "1,2", "--jobs", "2",
                 "--profile", "barn", "--out", str(out), "--json"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    runs = {r["world"]: r for r in result["runs"]}
    assert set(runs) == {"world_1", "world_2"}
    for run in runs.values():
        assert run["status"] in ("reached", "collision", "timeout")
        assert 4.0 < run["optimal_time"] < 10.0
        expected = barn.score(run["reached"], run["sim_time"], run["optimal_time"])
        assert run["score"] == pytest.approx(expected)
    overall = result["meta"]["barn"]["escape"]["all"]
    assert overall["worlds"] == 2
    assert overall["success"] + overall["collision"] + overall["timeout"] == pytest.approx(1.0)
    assert (out / "worlds" / "world_1.xml").is_file()
    report = (out / "report.md").read_text()
    assert "## BARN: the challenge's metrics" in report and "| world_2 | escape |" in report


def test_bench_barn_runs_the_barn_profile_unless_told_otherwise(barn_data, tmp_path, capsys):
    folder = str(barn_data / "worlds")
    for given, expected in (([], "barn"), (["--profile", "none"], "none")):
        out = tmp_path / expected
        code = main(["bench", "barn", folder, "--worlds", "1", "--jobs", "1", "--no-plots",
                     "--out", str(out), *given])
        assert code == 0
        printed = capsys.readouterr().out
        assert f"profile {expected} ->" in printed
        report = (out / "report.md").read_text()
        assert f"settings profile {expected}" in report and f"Profile: {expected}." in report
        settings = json.loads((out / "runs.json").read_text())["meta"]["settings"]
        assert settings["cruise_speed"] == (1.4 if expected == "barn" else 0.6)


def test_the_clock_starts_when_the_robot_has_moved_a_tenth_of_a_metre():
    import numpy as np

    times = np.array([0.0, 0.5, 1.0, 1.5])
    positions = np.array([[0.0, 0.0], [0.05, 0.0], [0.0, 0.12], [1.0, 0.0]])
    assert barn.clock_start(times, positions, np.zeros(2)) == 1.0
    assert barn.clock_start(times, np.zeros((4, 2)), np.zeros(2)) == 1.5
    assert barn.clock_start(np.array([]), np.zeros((0, 2)), np.zeros(2)) == 0.0
