"""A robot file's tracker settings: read from its numerics, replaced by a run's own."""

from __future__ import annotations

import pytest

from apf_mj.errors import ModelError
from apf_mj.model.resources import default_robot, robot_path
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.nav.track_params import TrackParams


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



@pytest.mark.parametrize(("numerics", "words"), [
    ('<numeric name="track_acel" data="1.5"/>', "did you mean 'track_accel'"),
    ('<numeric name="range_nosie" data="0.02"/>', "did you mean 'range_noise'"),
    ('<numeric name="wheel_accel_limt" data="20"/>', "did you mean 'wheel_accel_limit'"),
])
def test_a_robot_numeric_one_letter_off_a_setting_is_refused(worlds, tmp_path, numerics,
                                                             words):
    # Dropped without a word, it would leave the setting at its default.
    with pytest.raises(ModelError, match=words):
        load_scenario(worlds["empty"], _robot_with(tmp_path, numerics))


def test_a_robot_numeric_of_the_user_s_own_is_left_be(worlds, tmp_path):
    robot = load_scenario(worlds["empty"], _robot_with(
        tmp_path, '<numeric name="payload_mass" data="3"/>')).robot
    assert robot.tracking == TrackParams()
