"""Which settings a run gives, and how they meet a robot file's: jobs, sweeps, records, RL."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from apf_mj.api import simulate
from apf_mj.bench.suite import plan_suites
from apf_mj.bench.sweep import Grid, Plan
from apf_mj.cli.main import main
from apf_mj.errors import ModelError
from apf_mj.model.resources import default_robot, robot_path
from apf_mj.model.world import load_scenario
from apf_mj.nav.fields import ApfParams
from apf_mj.nav.methods import Settings, controller_for, robot_settings, settings_now
from apf_mj.nav.track_params import TrackParams
from apf_mj.profiles import load_profile
from apf_mj.sim.config import RunConfig

EMPTY = Path(__file__).parent.parent / "models/worlds/empty.xml"


def test_a_setting_the_run_gives_wins_even_at_its_default(worlds, tmp_path):
    diffbot = load_scenario(worlds["empty"], default_robot()).robot
    assert TrackParams().track_accel == 3.0
    given = Settings().with_values({"track_accel": 3.0}).for_world(True)
    assert controller_for(diffbot, "escape", given).tracking.track_accel == 3.0
    noisy = tmp_path / "noisy.xml"
    noisy.write_text(default_robot().read_text().replace(
        "<custom>", '<custom><numeric name="range_noise" data="0.03"/>', 1))
    robot = load_scenario(worlds["empty"], noisy).robot
    assert controller_for(robot, "modified").scan_noise.range_noise == 0.03
    off = Settings().with_values({"range_noise": 0})
    assert controller_for(robot, "modified", off).scan_noise.range_noise == 0.0
    # A Settings built in Python names nothing it gave: its values that differ still win.
    built = Settings(track=TrackParams(track_accel=2.0)).for_world(True)
    assert controller_for(diffbot, "escape", built).tracking.track_accel == 2.0


def test_settings_remember_what_was_given_through_profiles_and_sets(tmp_path):
    profile = tmp_path / "p.toml"
    profile.write_text("[settings]\ntrack_accel = 3.0\n")
    settings = load_profile(str(profile)).with_values({"eta": "1.5"})
    assert settings.given == {"track_accel", "eta"}
    assert settings.overrides() == {"track_accel": 3.0, "eta": 1.5}
    assert Settings().overrides() == {}
    assert len(Settings().values()) > 2


def test_a_bench_hands_its_runs_only_what_was_given_and_reports_what_ran(worlds):
    given = Settings().with_values({"track_accel": 3.0})
    plan = plan_suites([str(worlds["empty"])], default_robot(), ["escape"], given, RunConfig())
    assert [job.overrides for job in plan.jobs] == [(("track_accel", 3.0),)]
    plain = plan_suites([str(worlds["empty"])], default_robot(), ["escape"], Settings(),
                        RunConfig())
    assert [job.overrides for job in plain.jobs] == [()]
    # The report names what the robot ran with: the diffbot file's 1.5, or the run's 3.0.
    assert (plain.settings["track_accel"], plan.settings["track_accel"]) == (1.5, 3.0)


def test_a_runs_record_names_the_settings_it_ran_with(worlds):
    config = RunConfig(time_limit=0.05)
    own = simulate(worlds["empty"], "diffbot", "escape", config=config)
    assert own.settings["track_accel"] == 1.5
    given = simulate(worlds["empty"], "diffbot", "escape", settings={"track_accel": 3.0},
                     config=config)
    assert given.settings["track_accel"] == 3.0


def test_a_bench_keeps_the_values_of_settings_built_in_python(worlds):
    built = Settings(apf=ApfParams(eta=1.5)).with_values({"cruise_speed": 0.3})
    plan = plan_suites([str(worlds["empty"])], default_robot(), ["modified"], built,
                       RunConfig())
    assert dict(plan.jobs[0].overrides) == {"eta": 1.5, "cruise_speed": 0.3}
    assert Settings().with_values(dict(plan.jobs[0].overrides)).values() == built.values()


def test_a_sweep_saved_with_every_value_resumes_with_the_robot_files(tmp_path):
    # Before runs named what they were given, a saved plan's base held every setting, and
    # its runs took the robot file's wherever theirs was the default.
    every = {**Settings().values(), "eta": 1.5}
    plan = Plan((EMPTY,), default_robot(), ("modified",), Grid((("k", (0.3,)),)),
                base=tuple(every.items()))
    again = Plan.from_dict(json.loads(json.dumps(plan.to_dict())))
    assert again.base == (("eta", 1.5),)
    mine = Plan((EMPTY,), default_robot(), ("modified",), Grid((("k", (0.3,)),)),
                base=(("track_accel", 3.0),))
    assert Plan.from_dict(json.loads(json.dumps(mine.to_dict()))).base == mine.base
    assert again.settings()["track_accel"] == 1.5 and mine.settings()["track_accel"] == 3.0


def test_a_sweeps_report_names_what_its_robot_ran_with(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert main(["sweep", "--suite", "empty", "--methods", "modified", "--grid", "eta=1,2",
                 "--time-limit", "0.2", "--jobs", "1", "--no-plots", "--json",
                 "--out", str(out)]) == 0
    meta = json.loads(capsys.readouterr().out)["meta"]
    assert meta["settings"]["track_accel"] == 1.5


def test_a_robot_file_may_not_set_where_to_track(worlds, tmp_path):
    path = tmp_path / "r.xml"
    path.write_text(robot_path("jackal").read_text().replace(
        "<custom>", '<custom><numeric name="track" data="0"/>', 1))
    with pytest.raises(ModelError, match="track is a run's setting"):
        load_scenario(worlds["empty"], path)


def test_a_setting_changed_mid_run_keeps_within_the_robots_yaw_limit(worlds):
    jackal = load_scenario(worlds["empty"], robot_path("jackal")).robot
    assert jackal.max_yaw_rate == 4.0
    controller = controller_for(jackal, "escape", Settings().with_values({"max_yaw_rate": 6}))
    assert controller.heading.max_yaw_rate == 4.0
    controller.retune({"max_yaw_rate": 6})
    assert controller.heading.max_yaw_rate == 4.0
    controller.retune({"max_yaw_rate": 2})
    assert controller.heading.max_yaw_rate == 2.0


def test_the_rl_environment_puts_the_settings_noise_on_its_scan():
    gymnasium = pytest.importorskip("gymnasium", reason="the rl extra is not installed")
    from apf_mj.rl.env import NavigateEnv

    exact, _ = NavigateEnv(world="clutter").reset(seed=0)
    noisy, _ = NavigateEnv(world="clutter", settings={"range_noise": 0.05}).reset(seed=0)
    again, _ = NavigateEnv(world="clutter", settings={"range_noise": 0.05}).reset(seed=0)
    assert gymnasium is not None and exact.shape == noisy.shape
    assert not np.allclose(exact, noisy) and np.array_equal(noisy, again)


def test_a_runs_record_names_the_settings_a_viewer_changed_mid_run(worlds):
    robot = load_scenario(worlds["empty"], default_robot()).robot
    settings = robot_settings(robot, Settings())
    controller = controller_for(robot, "modified", settings)
    assert settings_now(controller, settings).values() == settings.values()
    controller.retune({"eta": 2.5, "cruise_speed": 0.3, "safety_margin": 0.07})
    now = settings_now(controller, settings).values()
    assert (now["eta"], now["cruise_speed"], now["safety_margin"]) == (2.5, 0.3, 0.07)
    assert now["track_accel"] == 1.5
