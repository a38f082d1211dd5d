"""Hostile input, round fourteen: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import pytest
from conftest import one_error

from apf_mj.cli import main
from apf_mj.model.resources import default_robot
from apf_mj.model.world import load_scenario

_CRATE_SDF = """<sdf version="1.9"><world name="w">
<model name="crate"><static>1</static><pose>0 0 0.5 0 0 0</pose><link name="l">
<collision name="c"><geometry><box><size>1 1 1</size></box></geometry></collision></link></model>
</world></sdf>
"""


@pytest.mark.parametrize(("start", "goal", "which", "point"),
                         [("0,0,0", "5,0", "start", "(0, 0)"),
                          ("5,0,0", "0.4,-0.4", "goal", "(0.4, -0.4)")])
def test_import_sdf_refuses_a_start_or_goal_inside_an_obstacle(tmp_path, capsys, start, goal,
                                                               which, point):
    # Before: the world was written, and only 'apf-mj run' refused it.
    sdf = tmp_path / "w.world"
    sdf.write_text(_CRATE_SDF)
    out = tmp_path / "w.xml"
    assert main(["world", "import-sdf", str(sdf), "-o", str(out), "--start", start,
                 "--goal", goal]) == 2
    assert one_error(capsys) == (f"apf-mj: error: --{which}: SDF file {sdf}: {which} {point} "
                                 "is inside obstacle '0000:crate/l/c'")
    assert not out.exists()


def test_import_sdf_still_writes_a_world_whose_start_and_goal_are_clear(tmp_path, capsys):
    sdf = tmp_path / "w.world"
    sdf.write_text(_CRATE_SDF)
    out = tmp_path / "w.xml"
    assert main(["world", "import-sdf", str(sdf), "-o", str(out), "--start", "-2,0,0",
                 "--goal", "0.6,0"]) == 0  # 0.1 m past the crate's side
    scenario = load_scenario(out, default_robot())
    assert [o.name for o in scenario.obstacles] == ["0000:crate/l/c"]


@pytest.mark.parametrize("text", ['"1.5"', "'1.5'", '"abc"', '""'])
def test_a_profile_giving_a_number_as_a_string_is_refused(tmp_path, capsys, text):
    # Before: eta = "1.5" ran as eta 1.5 without a word, though a profile holds numbers.
    profile = tmp_path / "p.toml"
    profile.write_text(f"[settings]\neta = {text}\n")
    assert main(["run", "--world", "empty", "--time-limit", "0.2", "--no-record",
                 "--profile", str(profile)]) == 2
    assert one_error(capsys) == (f"apf-mj: error: --profile: profile {profile}: parameter eta "
                                 f"must be a number, not the string {text[1:-1]!r}; write it "
                                 "without quotes")


def test_set_on_the_command_line_still_parses_its_text(tmp_path):
    from apf_mj.profiles import load_profile

    profile = tmp_path / "p.toml"
    profile.write_text("[settings]\neta = 1.5\nstuck_window = 3\n")
    assert load_profile(str(profile)).apf.eta == 1.5
    assert main(["run", "--world", "empty", "--time-limit", "0.2", "--no-record",
                 "--profile", str(profile), "--set", "eta=2.5"]) == 1


@pytest.mark.parametrize(("key", "data"), [("speeds", "points=3,3;4,4 speeds=1,,2"),
                                           ("points", "points=3,3;;4,4 speeds=1"),
                                           ("points", "points=3,3;4,4; speeds=1"),
                                           ("speeds", "points=3,3;4,4 speeds=,1")])
def test_a_mover_text_with_an_empty_item_is_refused(key, data):
    from apf_mj.errors import ModelError
    from apf_mj.movers.spec import parse

    # Before: the empty item was dropped, so 1,,2 ran as two speeds, 1 and 2.
    with pytest.raises(ModelError, match=f"mover 'p': {key}=.* has an empty item"):
        parse("p", f"motion=path mode=loop {data}")
    assert parse("p", "motion=path points=3,3;4,4 speeds=1,2").speeds == (1.0, 2.0)


@pytest.mark.parametrize(("old", "new", "says"), [
    ('pos="0 -0.155 0"', 'pos="0 0.155 0"',
     "robot wheels: drive track_width must be > 0, got 0.0 (the wheels' distance across the "
     "robot)"),
    ('joint="right_wheel_joint"', 'joint="left_wheel_joint"',
     "robot actuators 'left_wheel' and 'right_wheel' both drive joint 'left_wheel_joint'; "
     "each drives its own wheel"),
    ('ctrlrange="-20 20"', 'ctrlrange="0 20"',
     "robot wheels: drive max_wheel_speed must be > 0, got 0.0 (the smaller end of the "
     "wheels' ctrlrange, which must run from below 0 to above it)"),
])
def test_a_robot_whose_wheels_make_no_drive_is_named(tmp_path, capsys, old, new, says):
    # Before: 'drive track_width must be > 0, got 0.0', naming neither the robot file nor
    # what in it was wrong (both actuators on one joint said the same).
    text = default_robot().read_text()
    assert old in text
    robot = tmp_path / "r.xml"
    robot.write_text(text.replace(old, new))
    assert main(["run", "--world", "empty", "--time-limit", "0.2", "--no-record",
                 "--robot", str(robot)]) == 2
    assert one_error(capsys) == f"apf-mj: error: robot file {robot}: {says}"


@pytest.mark.parametrize(("key", "value", "says"), [
    ("grid", {"eta": ["1", "2"]}, "grid eta must be a list of numbers, got ['1', '2']"),
    ("grid", {"eta": "12"}, "grid eta must be a list of numbers, got '12'"),
    ("grid", {}, "no parameter swept: a sweep sweeps at least one"),
    ("grid", {"eta": []}, "grid eta: no values, in []"),
    ("grid", {"eta": [1, 1]}, "grid eta: a value is repeated, in [1, 1]"),
    ("seeds", "2", "seeds must be a whole number, got '2'"),
    ("seeds", 2.7, "seeds must be a whole number, got 2.7"),
    ("record", "false", "record must be true or false, got 'false'"),
    ("time_limit", "1", "time_limit must be a number, got '1'"),
    ("worlds", "abc", "worlds must be a list of paths, got 'abc'"),
    ("worlds", [], "no worlds: a sweep runs in at least one"),
    ("robot", None, "robot must be a path, got None"),
])
def test_resume_refuses_a_sweep_plan_of_the_wrong_types(tmp_path, capsys, key, value, says):
    import json

    # Before: string grid values and an empty grid were tracebacks; seeds "2" and 2.7 ran as
    # 2, record "false" recorded every run, worlds "abc" were the worlds a, b and c.
    out = tmp_path / "s"
    assert main(["sweep", "--suite", "basic", "--methods", "modified", "--jobs", "1",
                 "--time-limit", "0.2", "--no-plots", "--grid", "eta=1", "--out",
                 str(out)]) == 0
    plan = json.loads((out / "sweep.json").read_text())
    plan[key] = value
    (out / "sweep.json").write_text(json.dumps(plan))
    (out / "runs.jsonl").unlink()
    capsys.readouterr()
    assert main(["sweep", "--resume", str(out), "--jobs", "1", "--no-plots"]) == 2
    assert one_error(capsys) == (f"apf-mj: error: --resume: {out / 'sweep.json'}: not a sweep "
                                 f"plan ({says})")
    assert not (out / "runs.jsonl").exists()


def test_the_api_refuses_a_setting_given_as_a_string():
    import apf_mj
    from apf_mj.errors import ParameterError

    # Before: {"eta": "1.5"} ran as eta 1.5, and {"carve": "x"} said "got 'x'".
    with pytest.raises(ParameterError, match="parameter eta must be a number, not the "
                                             "string '1.5'; write it without quotes"):
        apf_mj.simulate("empty", settings={"eta": "1.5"})
    with pytest.raises(ParameterError, match="parameter carve must be a whole number, not the "
                                             "string '2'"):
        apf_mj.run_bench(["basic"], ["modified"], settings={"carve": "2"})


def test_the_api_refuses_a_whole_settings_with_a_profile_it_would_drop():
    import apf_mj
    from apf_mj.errors import ParameterError

    # Before: the profile was read, then dropped without a word: the run had none of it.
    with pytest.raises(ParameterError, match="settings: a Settings holds every value, so "
                                             "profile 'barn' would do nothing"):
        apf_mj.simulate("empty", settings=apf_mj.Settings(), profile="barn")


def test_the_rl_environments_refuse_a_setting_given_as_a_string():
    pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")
    pytest.importorskip("pettingzoo", reason="the rl extra (pettingzoo) is not installed")
    from apf_mj.errors import ParameterError
    from apf_mj.rl import parallel_env
    from apf_mj.rl.env import NavigateEnv

    # Before: {"eta": "1.5"} was taken as 1.5, where simulate now refuses it.
    with pytest.raises(ParameterError, match="parameter eta must be a number, not the string"):
        NavigateEnv(world="empty", settings={"eta": "1.5"})
    with pytest.raises(ParameterError, match="parameter eta must be a number, not the string"):
        parallel_env(worlds="swap", settings={"eta": "1.5"})


@pytest.mark.parametrize("name", ["run.mp4", "run.MKV"])
def test_run_refuses_a_recording_named_as_a_video(tmp_path, capsys, name):
    # Before: an MCAP file was written under the video's name (and --video refuses .mcap).
    out = tmp_path / name
    assert main(["run", "--world", "empty", "--time-limit", "0.2", "--out", str(out)]) == 2
    assert one_error(capsys) == (f"apf-mj: error: --out {out}: named as a video "
                                 f"({out.suffix}), but it is an MCAP recording; name it "
                                 f"FILE.mcap, or give --video {out} for a video")
    assert list(tmp_path.iterdir()) == []


def test_recover_refuses_a_target_named_as_a_video(tmp_path, capsys):
    # Before: the salvaged MCAP was written as rec.mp4.
    source = tmp_path / "in.mcap"
    assert main(["run", "--world", "empty", "--time-limit", "0.2", "--out", str(source)]) == 1
    capsys.readouterr()
    assert main(["recover", str(source), str(tmp_path / "rec.mp4")]) == 2
    assert one_error(capsys) == (f"apf-mj: error: recovered file {tmp_path / 'rec.mp4'}: named "
                                 "as a video (.mp4), but it is an MCAP recording; name it "
                                 "FILE.mcap")
    assert [p.name for p in tmp_path.iterdir()] == ["in.mcap"]


def test_a_world_write_stopped_part_way_leaves_no_partial_file(tmp_path, capsys, monkeypatch):
    import apf_mj.outputs as outputs

    def stopped(fd: int) -> None:
        raise KeyboardInterrupt("SIGTERM")  # as the handler raises it, while the disk syncs

    # Before: w.xml.partial stayed, and the same command then said "w.xml.partial was left by
    # a writer that was stopped; salvage or delete it first" of a world of a few kilobytes.
    monkeypatch.setattr(outputs.os, "fsync", stopped)
    assert main(["world", "swap", "-o", str(tmp_path / "w.xml")]) == 143
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    capsys.readouterr()
    assert main(["world", "swap", "-o", str(tmp_path / "w.xml")]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["w.xml"]


def test_simulate_refuses_a_recording_named_as_a_video(tmp_path):
    import apf_mj
    from apf_mj.errors import InputError

    with pytest.raises(InputError, match=r"record .*run\.mov: named as a video \(\.mov\)"):
        apf_mj.simulate("empty", record=tmp_path / "run.mov")
    assert list(tmp_path.iterdir()) == []


def test_a_long_mover_route_is_checked_piece_by_piece_near_its_obstacles(tmp_path, monkeypatch):
    import apf_mj.model.world as world

    # Before: the whole route at once against every obstacle: 25 crates and a 76 km route
    # (coordinates within the 1e4 m limit) held 9 GB to load.
    crates = "".join(f'<geom type="box" size="0.2 0.2 0.5" pos="{x} {y} 0.5"/>'
                     for x in range(2, 12, 2) for y in range(-6, 7, 3))
    (tmp_path / "w.xml").write_text(f"""<mujoco><worldbody>
  <geom name="floor" type="plane" size="10 10 0.05"/>
  <site name="start" pos="0 0 0"/><site name="goal" pos="5 0 0"/>{crates}
  <body name="p" mocap="true" pos="3 3 0.85"><geom type="capsule" size="0.25 0.6"/></body>
</worldbody><custom><text name="apf_mj:mover:p"
  data="motion=path points=-9999,-9000;9999,-9000;9999,9000;-9999,9000 speeds=1"/></custom>
</mujoco>""")
    sizes = []
    original = world.first_containing

    def counted(obstacles, points):
        sizes.append(len(obstacles) * len(points))
        return original(obstacles, points)

    monkeypatch.setattr(world, "first_containing", counted)
    load_scenario(tmp_path / "w.xml", default_robot())
    assert sizes and max(sizes) <= 25 * 4 * 400  # obstacles x heights x one piece's points
    # And a route through a crate is still refused, where it enters.
    (tmp_path / "w.xml").write_text((tmp_path / "w.xml").read_text().replace(
        "-9999,-9000;9999,-9000;9999,9000;-9999,9000", "-30,-6;30,-6"))
    from apf_mj.errors import ModelError

    with pytest.raises(ModelError, match=r"its path runs through obstacle 'geom 1' at "
                                         r"\(1\.80, -6\.00\)"):
        load_scenario(tmp_path / "w.xml", default_robot())


@pytest.mark.parametrize("layout", [[], ["--layout", "rooms"]])
def test_a_mover_speed_that_rounds_to_zero_is_refused_as_the_option(tmp_path, capsys, layout):
    # Before: "mover 'mover_00': every speed must be above 0 and at most 5 m/s", naming no
    # option, of 1e-300, which is above 0: the world file rounds speeds to 0.001 m/s.
    assert main(["world", "random", *layout, "--movers", "1", "--mover-speed", "1e-300",
                 "-o", str(tmp_path / "w.xml")]) == 2
    assert one_error(capsys) == ("apf-mj: error: --mover-speed: mover speeds are written to "
                                 "0.001 m/s, so LO must be at least 0.001, got 1e-300")
    assert list(tmp_path.iterdir()) == []


def test_sweep_refuses_a_batch_that_no_method_of_it_can_use(tmp_path, capsys):
    # Before: --batch 4 with escape alone ran every run one by one, without a word.
    out = tmp_path / "s"
    assert main(["sweep", "--suite", "empty", "--methods", "escape", "--grid", "eta=1",
                 "--batch", "4", "--jobs", "1", "--time-limit", "0.2", "--no-plots",
                 "--out", str(out)]) == 2
    assert one_error(capsys) == (
        "apf-mj: error: --batch steps runs of a field method (classic, modified) together; the "
        "sweep's methods (escape) have none, so it would do nothing: drop --batch or add a "
        "field method")
    assert list(tmp_path.iterdir()) == []
