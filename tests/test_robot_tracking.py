"""A robot file's tracker and noise settings: read from its numerics, replaced by a run's own."""

from __future__ import annotations

import pytest

from apf_mj.api import simulate
from apf_mj.bench.suite import plan_suites
from apf_mj.errors import ModelError
from apf_mj.model.resources import default_robot, robot_path
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.nav.track_params import TrackParams
from apf_mj.profiles import load_profile
from apf_mj.sim.config import RunConfig


def _robot_with(tmp_path, numerics: str):
    text = robot_path("jackal").read_text()  # sets no tracker numerics
    path = tmp_path / "tracking_robot.xml"
    path.write_text(text.replace("<custom>", f"<custom>{numerics}", 1))
    return path


def _tracking(robot, values=None):
    settings = Settings().with_values(values or {}).for_world(True)
    return controller_for(robot, "escape", settings).tracking


def test_the_diffbot_tracks_with_its_own_process_noise_and_the_jackal_with_the_default(worlds):
    diffbot = load_scenario(worlds["empty"], default_robot()).robot
    jackal = load_scenario(worlds["empty"], robot_path("jackal")).robot
    assert diffbot.tracking.track_accel == 1.5
    assert jackal.tracking == TrackParams()
    assert _tracking(diffbot).track_accel == 1.5
    assert _tracking(jackal).track_accel == TrackParams().track_accel
    assert _tracking(diffbot).tracks  # the world's track=1 stays the run's


def test_a_run_setting_replaces_the_robot_files_and_the_rest_stay(worlds, tmp_path):
    robot = load_scenario(worlds["empty"], _robot_with(
        tmp_path, '<numeric name="track_accel" data="1.2"/>'
                  '<numeric name="track_confirm" data="4"/>')).robot
    assert (robot.tracking.track_accel, robot.tracking.track_confirm) == (1.2, 4)
    mine = _tracking(robot)
    assert (mine.track_accel, mine.track_confirm) == (1.2, 4)
    theirs = _tracking(robot, {"track_accel": 2.5})
    assert (theirs.track_accel, theirs.track_confirm) == (2.5, 4)


@pytest.mark.parametrize(("numerics", "words"), [
    ('<numeric name="track_confirm" data="1.5"/>', "track_confirm must be a whole number"),
    ('<numeric name="track_accel" data="-1"/>', "track_accel"),
    ('<numeric name="track_accel" data="1 2"/>', "must hold one number"),
])
def test_a_robot_file_with_impossible_tracker_settings_is_refused(worlds, tmp_path, numerics,
                                                                 words):
    with pytest.raises(ModelError, match=words):
        load_scenario(worlds["empty"], _robot_with(tmp_path, numerics))


def test_a_setting_the_run_gives_wins_even_at_its_default(worlds, tmp_path):
    diffbot = load_scenario(worlds["empty"], default_robot()).robot
    assert TrackParams().track_accel == 3.0
    assert _tracking(diffbot, {"track_accel": 3.0}).track_accel == 3.0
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
    assert settings.given_values() == {"track_accel": 3.0, "eta": 1.5}
    assert Settings().given_values() == {}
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
