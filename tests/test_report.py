"""Bench results on disk: the tables, the Markdown report and the BARN figures."""

from __future__ import annotations

import csv
import json

import pytest

from apf_mj.bench import report
from apf_mj.bench.outputs import summarise

META = {"worlds": 2, "command": "apf-mj bench --jobs 1", "jobs": 1, "wall_time": 3.24,
        "apf_mj_version": "9.9", "mujoco_version": "3.x", "robot": "diffbot"}


def record(world: str, method: str, status: str = "reached", **extra) -> dict:
    reached = status == "reached"
    base = {"world": world, "method": method, "status": status, "reached": reached,
            "sim_time": 12.0, "iterations": 600, "path_length": 8.0, "shortest_path": 6.4,
            "path_ratio": 1.25, "min_clearance": 0.123456, "final_distance": 0.1 if reached
            else 2.5, "heading_change_per_m": 0.5, "yaw_reversals": 2, "escapes": 0,
            "diagnosis": "" if reached else "local minimum", "detail": "" if reached
            else "stopped at x", "wall_time": 0.5, "trail": [[0.0, 0.0], [1.0, 1.0]]}
    return {**base, **extra}


RECORDS = [
    record("one", "classic", sim_time=10.0, iterations=500),
    record("one", "modified", sim_time=14.0, iterations=700, path_ratio=None),
    record("two", "classic", "collision", sim_time=3.0),
    record("two", "modified", sim_time=20.0, shortest_path=None),
]
METHODS = ["classic", "modified"]


def rows(text: str, heading: str) -> list[list[str]]:
    """The body rows of the first table under ``heading``, cells stripped."""
    lines = text.splitlines()
    start = lines.index(heading)
    table = []
    for line in lines[start + 1:]:
        if line.startswith("## "):
            break
        if line.startswith("|"):
            table.append([c.strip() for c in line.strip("|").split("|")])
        elif table:
            break
    return [r for r in table[1:] if not set("".join(r)) <= set("- ")]


def test_per_method_table_counts_outcomes_and_averages_successes():
    text = report.markdown(RECORDS, summarise(RECORDS, METHODS), META, METHODS, {})
    assert text.startswith("# apf-mj bench: report\n")
    assert "- 4 runs: 2 worlds x 2 methods, 1 jobs, 3.2 s wall time" in text
    table = {r[0]: r for r in rows(text, "## Per method")}
    assert set(table) == {"classic", "modified"}
    classic, modified = table["classic"], table["modified"]
    assert classic[1:5] == ["1/2 (50.0 %)", "1", "0", "0"]
    assert classic[5] == "10.0 (10.0)"  # the collision's 3 s is not averaged in
    assert classic[6] == "500 (500)"
    assert modified[1] == "2/2 (100.0 %)"
    assert modified[5] == "17.0 (17.0)"
    assert modified[8] == "1.25 (1.25)"  # the run without a ratio is left out
    assert modified[9] == "0.123 (0.123)"


def test_failures_are_listed_with_why_and_every_run_is_shown():
    text = report.markdown(RECORDS, summarise(RECORDS, METHODS), META, METHODS, {})
    failures = rows(text, "## Runs that did not reach the goal")
    assert failures == [["two", "classic", "collision", "local minimum", "2.50", "stopped at x"]]
    every = rows(text, "## Every run")
    assert [r[:3] for r in every] == [["one", "classic", "reached"], ["one", "modified", "reached"],
                                      ["two", "classic", "collision"],
                                      ["two", "modified", "reached"]]
    # Missing values print as "-", clearances with three digits.
    assert every[1][7] == "-" and every[3][6] == "-"
    assert every[0][3:9] == ["10.0", "500", "8.0", "6.4", "1.25", "0.123"]
    assert "## Pictures" not in text
    assert "## BARN" not in text and "paper's Tables" not in text


def test_no_failures_and_pictures_and_extra_columns():
    good = [{**r, "eta": {"classic": 1.0, "modified": 2.5}[r["method"]]}
            for r in RECORDS if r["reached"]]
    text = report.markdown(good, summarise(good, METHODS), META, METHODS,
                           {"summary": "summary.png", "one": "world_one.png"}, columns=["eta"])
    assert "None: every run reached its goal." in text
    assert "![summary](summary.png)" in text and "![one](world_one.png)" in text
    every = rows(text, "## Every run")
    assert every[0][:4] == ["one", "classic", "1.000", "reached"]
    assert every[1][2] == "2.500"


def test_paper_table_appears_for_paper_worlds_with_both_methods():
    records = [record("paper_env1", "classic", sim_time=41.5, iterations=2075),
               record("paper_env1", "modified", "timeout", sim_time=60.0)]
    meta = {**META, "worlds": 1}
    text = report.markdown(records, summarise(records, METHODS), meta, METHODS, {})
    table = rows(text, "## The paper's Tables 1 and 2: existing (classic) vs proposed (modified)")
    assert table == [
        ["paper_env1", "classic", "200", "400", "reached", "2075", "41.5", "8.0"],
        ["paper_env1", "modified", "150", "300", "timeout", "600", "60.0", "8.0"],
    ]
    # Only one of the two methods: no paper table.
    only = report.markdown(records[:1], summarise(records[:1], ["classic"]), meta, ["classic"],
                           {})
    assert "paper's Tables" not in only


def test_write_tables_writes_the_named_columns_and_json_without_trails(tmp_path):
    meta = {"kind": "bench"}
    summary = summarise(RECORDS, METHODS)
    paths = report.write_tables(tmp_path, RECORDS, summary, meta, ["world", "method", "status"])
    assert paths == {"csv": tmp_path / "runs.csv", "json": tmp_path / "runs.json"}
    with paths["csv"].open() as f:
        table = list(csv.reader(f))
    assert table[0] == ["world", "method", "status"]
    assert table[3] == ["two", "classic", "collision"]
    data = json.loads(paths["json"].read_text())
    assert data["meta"] == meta and data["summary"] == summary
    assert len(data["runs"]) == 4 and all("trail" not in r for r in data["runs"])
    assert data["runs"][0]["sim_time"] == 10.0
    assert "trail" in RECORDS[0]  # the caller's records are not changed


# BARN: even world numbers are tuning worlds, odd ones held out.
BARN = [
    record("world_0", "modified", sim_time=10.0, score=0.2),
    record("world_1", "modified", "collision", sim_time=4.0, score=0.0),
    record("world_2", "modified", sim_time=20.0, score=0.1),
    record("world_3", "modified", "timeout", sim_time=100.0, score=0.0),
    record("world_5", "modified", sim_time=30.0, score=0.3),
    record("world_0", "classic", "stuck", sim_time=50.0, score=0.0),
]


def test_barn_summary_on_a_hand_made_set():
    summary = report.barn_summary(BARN, ["modified", "classic"])
    every = summary["modified"]["all"]
    assert every["worlds"] == 5
    assert every["success"] == pytest.approx(3 / 5)
    assert every["collision"] == pytest.approx(1 / 5)
    assert every["timeout"] == pytest.approx(1 / 5)
    assert every["mean_time"] == pytest.approx(20.0)  # (10 + 20 + 30) / 3
    assert every["score"] == pytest.approx(0.6 / 5)
    tuning = summary["modified"]["tuning"]  # worlds 0 and 2
    assert (tuning["worlds"], tuning["success"], tuning["collision"], tuning["timeout"]) == \
        (2, 1.0, 0.0, 0.0)
    assert tuning["mean_time"] == pytest.approx(15.0)
    assert tuning["score"] == pytest.approx(0.15)
    held = summary["modified"]["held_out"]  # worlds 1, 3 and 5
    assert held["worlds"] == 3
    assert held["success"] == pytest.approx(1 / 3)
    assert held["collision"] == pytest.approx(1 / 3)
    assert held["timeout"] == pytest.approx(1 / 3)
    assert held["mean_time"] == pytest.approx(30.0)
    assert held["score"] == pytest.approx(0.1)
    # A stuck run counts as a timeout; a part without worlds has zeros and no mean time.
    classic = summary["classic"]
    assert classic["all"]["timeout"] == 1.0 and classic["all"]["mean_time"] is None
    assert classic["held_out"] == {"worlds": 0, "success": 0.0, "collision": 0.0,
                                   "timeout": 0.0, "mean_time": None, "score": 0.0}


def test_barn_section_of_the_report():
    records = [{**r, "optimal_time": 5.0} for r in BARN]
    methods = ["modified", "classic"]
    meta = {**META, "worlds": 5, "barn": report.barn_summary(records, methods),
            "profile": "barn"}
    text = report.markdown(records, summarise(records, methods), meta, methods, {})
    parts = rows(text, "## BARN: the challenge's metrics")
    # The classic held-out part has no worlds and gets no row.
    assert [r[:3] for r in parts] == [["modified", "5", "all"], ["modified", "2", "tuning"],
                                      ["modified", "3", "held_out"], ["classic", "1", "all"],
                                      ["classic", "1", "tuning"]]
    assert parts[0][3:] == ["0.600", "0.200", "0.200", "20.0", "0.1200"]
    assert parts[3][6] == "-"
    assert "Profile: barn." in text
    # The per-world table is sorted by world number, then method.
    lines = text.splitlines()
    head = lines.index("| world | method | outcome | time [s] | T_opt [s] | score "
                       "| min clearance [m] |")
    worlds = [line.split("|")[1:3] for line in lines[head + 2:head + 8]]
    assert [(w.strip(), m.strip()) for w, m in worlds] == [
        ("world_0", "classic"), ("world_0", "modified"), ("world_1", "modified"),
        ("world_2", "modified"), ("world_3", "modified"), ("world_5", "modified")]


def test_barn_picks_failures_first_then_the_best_and_worst_successes():
    records = [record(f"world_{i}", "modified", "reached" if i > 2 else "timeout",
                      score=i / 10) for i in range(10)]
    picks = report.barn_picks(records, count=4)
    assert {"world_0", "world_1"} <= picks  # failures, up to half the count
    assert {"world_3", "world_9"} <= picks  # worst and best success
    assert len(picks) == 4
    few = report.barn_picks(records[:2], count=6)
    assert few == {"world_0", "world_1"}
