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
