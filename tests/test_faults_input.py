"""Hostile input: refused at once with a message naming what is wrong, never run wrongly."""

from __future__ import annotations

import json
import math
import shutil
import time
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import world_xml

from apf_mj.cli import main
from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.sdf import read_sdf

QUICK = ["--time-limit", "0.2", "--no-record"]
BOX = '<geom name="crate" type="box" size="0.3 0.3 0.5" pos="2 1 0.5"/>'


def _sdf(pose: str) -> str:
    return f"""<?xml version="1.0"?>
<sdf version="1.7"><world name="w">
  <model name="crate"><static>1</static>
    {pose}
    <link name="l"><collision name="c"><geometry><box><size>1 2 1</size></box></geometry>
    </collision></link></model>
</world></sdf>
"""


def test_sdf_pose_in_degrees_is_honoured(tmp_path):
    degrees, radians = tmp_path / "d.world", tmp_path / "r.world"
    degrees.write_text(_sdf('<pose degrees="true">1 2 0.5 0 0 90</pose>'))
    radians.write_text(_sdf(f"<pose>1 2 0.5 0 0 {math.pi / 2}</pose>"))
    a, b = read_sdf(degrees).shapes[0], read_sdf(radians).shapes[0]
    np.testing.assert_allclose(a.quat, b.quat, atol=1e-12)
    np.testing.assert_allclose(a.quat, [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_sdf_non_finite_pose_is_refused_with_element_and_line(tmp_path, capsys, value):
    sdf, out = tmp_path / "w.world", tmp_path / "w.xml"
    sdf.write_text(_sdf(f"<pose>1 {value} 0.5 0 0 0</pose>"))
    assert main(["world", "import-sdf", str(sdf), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "line 4: <pose> of model 'crate'" in err and "must be finite" in err
    assert not out.exists()


def test_world_random_refuses_a_negative_seed(tmp_path, capsys):
    assert main(["world", "random", "--seed", "-1", "-o", str(tmp_path / "w.xml")]) == 2
    err = capsys.readouterr().err
    assert "--seed" in err and "whole number >= 0" in err and "Traceback" not in err


@pytest.mark.parametrize("args, option", [
    (["--size", "1e6"], "--size"),
    (["--size", "1e4", "--density", "0.01"], "--size"),
    (["--clearance", "100"], "--clearance"),
    (["--density", "0.5"], "--density"),
])
def test_world_random_bounds_fail_at_once_naming_the_option(tmp_path, capsys, args, option):
    started = time.perf_counter()
    assert main(["world", "random", *args, "-o", str(tmp_path / "w.xml")]) == 2
    assert time.perf_counter() - started < 2.0
    err = capsys.readouterr().err
    assert err.startswith(f"apf-mj: error: {option}: ")
    assert "--density" not in err or option == "--density"


def test_world_random_advertised_maximum_density_succeeds(tmp_path, capsys):
    assert main(["world", "random", "--size", "8", "--density", "0.4",
                 "-o", str(tmp_path / "w.xml")]) == 0


@pytest.mark.parametrize("geom, what", [
    ('<geom name="huge" type="box" size="1e308 1 1" pos="3 3 0.5"/>', "size"),
    ('<geom name="huge" type="box" size="inf 1 1" pos="3 3 0.5"/>', "size"),
    ('<geom name="huge" type="box" size="1 1 1" pos="nan 3 0.5"/>', "pos='nan 3 0.5'"),
    ('<geom name="huge" type="sphere" size="0.5" pos="1e9 3 0.5"/>', "position"),
])
def test_absurd_geoms_are_refused_by_name(write_world, capsys, geom, what):
    world = write_world(geom)
    assert main(["run", "--world", str(world), *QUICK]) == 2
    err = capsys.readouterr().err
    assert f"geom 'huge' has {what}" in err and "collides" not in err


@pytest.mark.parametrize("floor", ["", '<geom name="floor" type="plane" size="10 10 0.05" '
                                       'contype="0" conaffinity="0"/>'])
def test_a_start_with_no_floor_under_it_is_refused(tmp_path, capsys, floor):
    path = tmp_path / "nofloor.xml"
    path.write_text(world_xml(BOX).replace(
        '<geom name="floor" type="plane" size="10 10 0.05"/>', floor))
    assert main(["run", "--world", str(path), *QUICK]) == 2
    assert "nothing holds the robot up at the start" in capsys.readouterr().err


def _robot(tmp_path, old: str, new: str):
    text = default_robot().read_text()
    assert old in text
    path = tmp_path / "robot.xml"
    path.write_text(text.replace(old, new))
    return path


def test_a_robot_with_motor_actuators_is_refused(tmp_path, capsys):
    robot = _robot(tmp_path, '<velocity name="left_wheel" class="wheel" joint="left_wheel_joint"/>',
                   '<motor name="left_wheel" joint="left_wheel_joint" ctrlrange="-20 20"/>')
    assert main(["run", "--world", "empty", "--robot", str(robot), *QUICK]) == 2
    err = capsys.readouterr().err
    assert str(robot) in err and "'left_wheel' must be a velocity actuator" in err


def test_a_negative_accel_limit_names_the_file_and_the_numeric(tmp_path, capsys):
    robot = _robot(tmp_path, '<numeric name="wheel_accel_limit" data="40"/>',
                   '<numeric name="wheel_accel_limit" data="-5"/>')
    assert main(["run", "--world", "empty", "--robot", str(robot), *QUICK]) == 2
    err = capsys.readouterr().err
    assert str(robot) in err and "'wheel_accel_limit'" in err and "got -5" in err


def test_negative_start_and_goal_are_accepted(capsys):
    assert main(["run", "--world", "empty", "--start", "-1,0,0", "--goal", "-1,-2",
                 "--json", *QUICK]) == 1
    assert json.loads(capsys.readouterr().out)["start"] == [-1.0, 0.0, 0.0]


@pytest.mark.parametrize("name", ["W.XML", "world_without_suffix"])
def test_world_files_need_not_end_in_lowercase_xml(tmp_path, capsys, name):
    path = tmp_path / name
    shutil.copy(builtin_worlds()["empty"], path)
    assert main(["run", "--world", str(path), *QUICK]) == 1
    assert "decoder" not in capsys.readouterr().err


def test_bench_takes_uppercase_worlds_and_names_every_broken_one(tmp_path, capsys):
    folder = tmp_path / "suite"
    folder.mkdir()
    (folder / "good.XML").write_text(world_xml(""))
    (folder / "bad1.xml").write_text("<mujoco><worldbody>")
    (folder / "bad2.xml").write_text(world_xml('<geom type="box" size="1 1 1" pos="0 0 0"/>'))
    assert main(["bench", "--suite", str(folder), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "2 of the 3 worlds do not load" in err and "bad1.xml" in err and "bad2.xml" in err
    (folder / "bad1.xml").unlink()
    (folder / "bad2.xml").unlink()
    assert main(["bench", "--suite", str(folder), "--methods", "modified", "--time-limit", "1",
                 "--no-plots", "--jobs", "1", "--out", str(tmp_path / "out2"), "--json"]) == 0
    assert [r["world"] for r in json.loads(capsys.readouterr().out)["runs"]] == ["good"]


def test_a_control_rate_too_low_is_refused(capsys):
    assert main(["run", "--world", "empty", "--control-rate", "0.001", *QUICK]) == 2
    assert capsys.readouterr().err.startswith("apf-mj: error: --control-rate: ")


def test_the_time_limit_holds_to_within_one_physics_step(capsys):
    assert main(["run", "--world", "empty", "--control-rate", "2", "--time-limit", "1.013",
                 "--no-record", "--json"]) == 1
    record = json.loads(capsys.readouterr().out)
    assert record["status"] == "timeout"
    assert 1.013 <= record["sim_time"] <= 1.013 + 0.002 + 1e-9


def test_an_escape_map_too_fine_for_the_world_is_refused_before_the_run(tmp_path, capsys):
    started = time.perf_counter()
    out = tmp_path / "x.mcap"
    assert main(["run", "--world", "clutter", "--method", "escape", "--set", "resolution=1e-6",
                 "--out", str(out)]) == 2
    assert time.perf_counter() - started < 3.0
    err = capsys.readouterr().err
    assert "--set resolution" in err and "too fine" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_failing_run_in_a_bench_is_an_error_record_and_the_others_go_on(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "--suite", "empty", "--methods", "escape,modified", "--set",
                 "resolution=1e-6", "--time-limit", "2", "--jobs", "1", "--no-plots",
                 "--out", str(out), "--json"]) == 0
    runs = {r["method"]: r for r in json.loads(capsys.readouterr().out)["runs"]}
    assert runs["escape"]["status"] == "error" and "too fine" in runs["escape"]["detail"]
    assert runs["modified"]["status"] in ("reached", "timeout")
    assert "escape" in (out / "report.md").read_text()


def test_live_speed_is_bounded_and_pacing_sees_a_stop(capsys):
    import foxglove

    from apf_mj.record.live import LiveServer

    assert main(["run", "--world", "empty", "--live", "--live-port", "0", "--live-speed",
                 "1e-6", *QUICK]) == 2
    assert "--live-speed: live speed must be 0 (unpaced) or from 0.01" in capsys.readouterr().err
    from apf_mj.model.world import load_scenario
    from apf_mj.nav.methods import controller_for
    from apf_mj.sim.config import RunConfig

    scenario = load_scenario(builtin_worlds()["empty"], default_robot())
    server = LiveServer(foxglove.Context(), port=0, speed=0.01)
    try:
        server.on_start(scenario, controller_for(scenario.robot, "modified"), RunConfig())
        server.stop_when = lambda: "SIGTERM"
        started = time.perf_counter()
        server.on_step(SimpleNamespace(time=100.0))  # 10 000 s ahead at this speed
        assert time.perf_counter() - started < 0.5
    finally:
        server.on_end(None)


def test_a_live_server_on_every_interface_is_warned_about(capsys):
    assert main(["run", "--world", "empty", "--live", "--live-host", "0.0.0.0",
                 "--live-port", "0", "--live-speed", "0", *QUICK]) == 1
    assert "no authentication" in capsys.readouterr().err


@pytest.mark.parametrize("host", ["", "bogus.invalid", "999.1.1.1"])
def test_a_live_host_it_cannot_serve_on_is_refused_without_the_warning(host, capsys):
    # The warning that the server is reachable from other machines is for a server that is.
    assert main(["run", "--world", "empty", "--live", "--live-host", host, "--live-port", "0",
                 *QUICK]) == 2
    err = capsys.readouterr().err.strip()
    assert "--live-host" in err or f"live server {host}" in err
    assert "no authentication" not in err and len(err.splitlines()) == 1


def test_start_and_goal_are_checked_against_every_obstacle_at_once(write_world, monkeypatch):
    from apf_mj.errors import PlacementError
    from apf_mj.model.world import Obstacle, load_scenario

    def one_by_one(*args):
        raise AssertionError("checked obstacle by obstacle")

    monkeypatch.setattr(Obstacle, "contains_points", one_by_one)
    posts = "".join(f'<geom name="p{i}" type="cylinder" size="0.1 0.5" pos="{i % 9 - 4} '
                    f'{i // 9 + 2} 0.5"/>' for i in range(200))
    world = write_world(posts + '<geom name="on_goal" type="box" size="0.3 0.3 0.5" '
                        'pos="4 0 0.5" euler="0 0 0.7"/>')
    with pytest.raises(PlacementError, match="goal .* inside obstacle 'on_goal'"):
        load_scenario(world, default_robot())


def test_loading_a_big_world_says_so(monkeypatch, capsys):
    from apf_mj.cli import common

    monkeypatch.setattr(common, "BIG_WORLD", 0)
    assert main(["run", "--world", "gnron", *QUICK]) == 1
    err = capsys.readouterr().err
    assert "apf-mj: loading" in err and "apf-mj: loaded" in err


def test_a_failing_run_in_a_sweep_is_recorded_once_and_resume_goes_on(write_world, tmp_path,
                                                                      capsys):
    world = write_world("")
    out = tmp_path / "sweep"
    assert main(["sweep", "--suite", str(world), "--methods", "escape", "--grid",
                 "resolution=1e-6,0.1", "--jobs", "1", "--time-limit", "1", "--no-plots",
                 "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    lines = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    statuses = sorted(r["status"] for r in lines)
    assert len(lines) == 2 and statuses[0] == "error" and statuses[1] != "error"
    assert main(["sweep", "--resume", str(out), "--no-plots"]) == 0
    assert "2 done, 0 to run" in capsys.readouterr().out


@pytest.mark.parametrize("option, value", [("--start", "1e300,0,0"), ("--goal", "0,-1e300")])
def test_a_start_or_goal_far_beyond_any_world_is_refused(capsys, option, value):
    assert main(["run", "--world", "empty", option, value, *QUICK]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"apf-mj: error: {option}: ") and "within 10000 m" in err


def test_world_random_count_is_bounded(tmp_path, capsys):
    assert main(["world", "random", "--count", "1000000000", "-o", str(tmp_path / "w")]) == 2
    assert "at most 100,000 worlds" in capsys.readouterr().err
    assert not (tmp_path / "w").exists()


def _robot_with(tmp_path, old: str, new: str):
    text = default_robot().read_text()
    assert old in text
    path = tmp_path / "robot.xml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("timestep", ["0", "-0.002", "inf", "5", "nan"])
def test_a_robot_s_physics_step_must_be_positive_and_short(tmp_path, capsys, timestep):
    # 0 gave a ZeroDivisionError traceback; -0.002, inf and 5 ran, as nonsense.
    robot = _robot_with(tmp_path, 'timestep="0.002"', f'timestep="{timestep}"')
    assert main(["run", "--world", "empty", "--robot", str(robot), *QUICK]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"robot file {robot}" in err and "Traceback" not in err
    assert "timestep" in err


def test_nesting_too_deep_for_mujoco_names_the_depth(tmp_path, capsys):
    # It said "malformed XML at line 5", of a file that is well-formed.
    bodies = "".join(f'<body name="b{i}" pos="0 0 0.01">' for i in range(600))
    world = tmp_path / "deep.xml"
    world.write_text(world_xml(bodies + '<geom size="0.1"/>' + "</body>" * 600))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "malformed" not in err
    assert "nested deeper than the 500 levels MuJoCo's XML parser reads" in err


def test_a_robot_with_too_many_rangefinders_is_refused_at_once(tmp_path, capsys):
    # 3,600 rays ran 70 s per simulated second; 100,000 did not finish one in 300 s.
    robot = _robot_with(tmp_path, 'replicate count="36" euler="0 0 0.17453292519943295"',
                        f'replicate count="3600" euler="0 0 {2 * math.pi / 3600!r}"')
    started = time.perf_counter()
    assert main(["run", "--world", "empty", "--robot", str(robot), *QUICK]) == 2
    err = capsys.readouterr().err
    assert time.perf_counter() - started < 20.0
    assert err.count("\n") == 1 and f"robot file {robot}" in err
    assert "3,600 rangefinders, more than the 1,000 allowed" in err
    from apf_mj.model.mjcf_files import rangefinders

    assert rangefinders(default_robot().read_text()) == 36  # as MuJoCo counts them
