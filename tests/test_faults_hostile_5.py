"""Hostile input, round five: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import one_error

import apf_mj
from apf_mj.cli import main
from apf_mj.errors import InputError, ModelError
from apf_mj.model.resources import builtin_worlds
from apf_mj.sim.config import RunConfig

QUICK = ["--time-limit", "0.2", "--no-record"]

FLEET = """<mujoco><worldbody><geom name="floor" type="plane" size="8 8 .1"/>{body}</worldbody>
<custom><text name="apf_mj:robot:r1" data="{r1}"/>
<text name="apf_mj:robot:r2" data="start=2,0,3.14 goal=-2,0"/></custom></mujoco>"""
MOVER_WORLD = """<mujoco><worldbody><geom name="floor" type="plane" size="8 8 .1"/>
<site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>
<body name="p" mocap="true" pos="0 3 0.86"><geom type="capsule" size="0.25 0.6"/></body>
</worldbody><custom><text name="apf_mj:mover:p" data="{data}"/></custom></mujoco>"""


def fleet(tmp_path: Path, r1: str, body: str = "") -> Path:
    world = tmp_path / "fleet.xml"
    world.write_text(FLEET.format(r1=r1, body=body))
    return world


def test_a_robot_model_that_is_a_world_file_says_so(tmp_path, capsys):
    # Before: "robot 'r1' has another physics step or integrator than the first robot's".
    (tmp_path / "room.xml").write_text(Path(builtin_worlds()["empty"]).read_text())
    world = tmp_path / "fleet.xml"
    world.write_text(FLEET.format(r1="start=-2,0,0 goal=2,0", body="").replace(
        'data="start=2,0,3.14 goal=-2,0"', 'data="start=2,0,3.14 goal=-2,0 model=room.xml"'))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    line = one_error(capsys)
    assert f"world file {world}: robot 'r2' (model 'room.xml'): robot file " in line
    assert line.endswith("it is a world file (a floor plane, a 'start' site, a 'goal' site), "
                         "not a robot")


def test_a_world_given_as_robot_says_it_is_a_world(tmp_path, capsys):
    # Before: "robot file W: robot has no actuator named 'left_wheel'; its actuators: none".
    world = fleet(tmp_path, "start=-2,0,0 goal=2,0")
    assert main(["run", "--world", "empty", "--robot", str(world), *QUICK]) == 2
    assert one_error(capsys).endswith("; it is a world file (a floor plane, robot texts), "
                                      "not a robot")


@pytest.mark.parametrize(("r1", "body", "message"), [
    # Before: run, the robot falling off the world's edge.
    ("start=-20,0,0 goal=2,0", "", "robot 'r1': nothing holds the robot up at the start (-20, 0)"),
    # Before: run, where a one-robot world refuses the geom.
    ("start=-2,0,0 goal=2,0", '<geom name="huge" type="box" pos="0 5 .2" size="1e9 .5 .2"/>',
     "geom 'huge' has size 1e+09 0.5 0.2: every value must be finite"),
    # Before: an empty model= or method= was the run's robot or method, silently.
    ("start=-2,0,0 goal=2,0 model=", "", "robot 'r1': model= has no value"),
    ("start=-2,0,0 goal=2,0 method=", "", "robot 'r1': method= has no value"),
])
def test_a_fleet_world_is_checked_as_a_one_robot_world_is(tmp_path, capsys, r1, body, message):
    world = fleet(tmp_path, r1, body)
    assert main(["run", "--world", str(world), *QUICK]) == 2
    line = one_error(capsys)
    assert f"world file {world}: " in line and message in line


@pytest.mark.parametrize("call", [
    lambda world: apf_mj.simulate(world, config=RunConfig(time_limit=0.2)),
    lambda world: apf_mj.simulate_batch(["empty", world], config=RunConfig(time_limit=0.2)),
])
def test_the_api_on_a_fleet_world_says_it_holds_several_robots(tmp_path, call):
    # Before: "world file W: no 'start' site and no start given" (perf and sweep too).
    world = fleet(tmp_path, "start=-2,0,0 goal=2,0")
    with pytest.raises(ModelError, match=r"holds 2 robots \(r1, r2\), each with its own start"):
        call(world)


def test_perf_on_a_fleet_world_says_it_holds_several_robots(tmp_path, capsys):
    world = fleet(tmp_path, "start=-2,0,0 goal=2,0")
    assert main(["perf", "--world", str(world), "--duration", "0.2", "--repeats", "1"]) == 2
    assert "holds 2 robots (r1, r2)" in one_error(capsys)


@pytest.mark.parametrize(("data", "message"), [
    # Before: the body stood at (0, 3), the route put it on the robot, and the run was a
    # collision at its first step.
    ("motion=path speeds=1 points=0,0;0,3",
     "start site: the robot at (0, 0) collides with obstacle 'p' at t=0"),
    ("motion=curve speeds=1 points=0,0;1,3;-1,3", "collides with obstacle 'p' at t=0"),
    # Before: a still mover, the points and speeds ignored.
    ("speeds=1 points=0,3;0,-3", "points and speeds given, but its motion is still"),
    ("motion=still points=0,3;0,-3", "points given, but its motion is still"),
])
def test_a_mover_on_the_start_or_with_a_route_it_ignores_is_refused(tmp_path, capsys, data,
                                                                   message):
    world = tmp_path / "movers.xml"
    world.write_text(MOVER_WORLD.format(data=data))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    line = one_error(capsys)
    assert f"world file {world}: " in line and message in line


def test_a_route_clear_of_the_start_still_runs(tmp_path):
    world = tmp_path / "movers.xml"
    world.write_text(MOVER_WORLD.format(data="motion=path speeds=1 points=0,2;0,3"))
    outcome = apf_mj.simulate(world, config=RunConfig(time_limit=0.2))
    assert outcome.status == "timeout"


def test_a_fleet_robot_on_a_movers_route_start_is_refused(tmp_path):
    body = '<body name="p" mocap="true" pos="0 3 0.86"><geom type="capsule" size="0.25 0.6"/>' \
           '</body>'
    world = fleet(tmp_path, "start=-2,0,0 goal=2,0", body)
    world.write_text(world.read_text().replace(
        "<custom>", '<custom><text name="apf_mj:mover:p" data="motion=path speeds=1 '
                    'points=-2,0;0,3"/>'))
    from apf_mj.model.fleet import load_fleet
    from apf_mj.model.resources import default_robot

    with pytest.raises(InputError, match=r"robot 'r1': the robot at \(-2, 0\) collides with "
                                         "obstacle 'p'"):
        load_fleet(world, default_robot())


def test_a_sweep_of_a_world_that_does_not_load_leaves_no_folder(tmp_path, capsys):
    # Before: the folder was made, with sweep.json in it, and left.
    world = tmp_path / "movers.xml"
    world.write_text(MOVER_WORLD.format(data="motion=path speeds=1 points=0,nan;0,-3"))
    out = tmp_path / "sweep"
    assert main(["sweep", "--grid", "eta=1,2", "--suite", str(world), "--time-limit", "0.2",
                 "--out", str(out), "--no-plots"]) == 2
    assert "every point must be finite" in one_error(capsys)
    assert not out.exists()
    given = tmp_path / "given"  # a folder given empty is left as it was: empty
    given.mkdir()
    assert main(["sweep", "--grid", "eta=1,2", "--suite", str(world), "--time-limit", "0.2",
                 "--out", str(given), "--no-plots"]) == 2
    one_error(capsys)
    assert list(given.iterdir()) == []


def test_perf_refuses_a_duration_too_short_to_measure(capsys):
    # Before: a ZeroDivisionError traceback, exit 1.
    assert main(["perf", "--duration", "1e-6", "--repeats", "1"]) == 2
    assert one_error(capsys) == "apf-mj: error: argument --duration: at least 0.1 s, got '1e-6'"


@pytest.mark.parametrize(("rate", "shown"), [
    # Before: a video of 1e9 frames per second that no player decodes, and exit 1.
    ("1e9", "1e+09"),
    # Before: 1 frame, and the video's rate PyAV's default, 24 frames per second.
    ("1e-9", "1e-09"),
])
def test_a_camera_rate_no_video_can_play_is_refused(tmp_path, capsys, rate, shown):
    video = tmp_path / "v.mp4"
    assert main(["run", "--world", "empty", *QUICK, "--video", str(video),
                 "--camera-rate", rate]) == 2
    assert one_error(capsys) == (f"apf-mj: error: --camera-rate {shown}: from 0.01 Hz to the "
                                 "control rate, 50 Hz (a frame is rendered at a controller "
                                 "update at most)")
    assert list(tmp_path.iterdir()) == []


def test_an_output_under_a_file_says_it_is_a_file(tmp_path, capsys):
    # Before: "folder F does not exist", of a file that does.
    blocker = tmp_path / "afile"
    blocker.write_text("")
    assert main(["run", "--world", "empty", "--time-limit", "0.2",
                 "--out", str(blocker / "x.mcap")]) == 2
    assert one_error(capsys).endswith(f"x.mcap: {blocker} is a file, not a folder")
    assert main(["bench", "--suite", "empty", "--out", str(blocker / "sub" / "b")]) == 2
    assert one_error(capsys).endswith(f"{blocker} is a file, not a folder")


def test_an_existing_video_says_force_replaces_it(tmp_path, capsys):
    # Before: "--video: video V: exists; not overwritten", without the hint --out has.
    pytest.importorskip("av")
    video = tmp_path / "v.mkv"
    video.write_bytes(b"mine")
    assert main(["run", "--world", "empty", *QUICK, "--video", str(video)]) == 2
    assert one_error(capsys).endswith("exists; not overwritten; --force replaces it")
    assert video.read_bytes() == b"mine"


def test_a_policy_that_fails_at_once_announces_its_compile_once(tmp_path):
    # Before: every such run said its kernels compile now, since none was ever recorded.
    import subprocess
    import sys

    from apf_mj.nav import jit

    folder = jit.cache_folder()  # the one the subprocesses use: same sources, same place
    if folder is None or jit._disabled():
        pytest.skip("no kernel cache to record in")
    (folder / "uses-policy.json").unlink(missing_ok=True)
    script = tmp_path / "policies.py"
    script.write_text("def raises(observation):\n    raise ValueError('no weights')\n")
    command = [sys.executable, "-m", "apf_mj", "run", "--world", "empty", *QUICK, "--method",
               f"policy:{script}:raises"]
    for _ in range(2):  # each process as a user's next run
        result = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path,
                                check=False)
        assert result.returncode == 2, result.stderr
    assert (folder / "uses-policy.json").exists()
    assert "compiling" not in result.stderr, result.stderr


def test_info_on_a_fleet_recording_does_not_call_it_unfinished(tmp_path, capsys):
    # Before: "outcome none recorded (the run did not finish the file)" of a complete file.
    world = fleet(tmp_path, "start=-2,0,0 goal=2,0")
    out = tmp_path / "fleet.mcap"
    assert main(["run", "--world", str(world), "--time-limit", "0.2", "--out", str(out)]) == 1
    capsys.readouterr()
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"{out}: complete" in text and "did not finish" not in text
    assert "a recording of several robots has none" in text


def test_simulate_batch_of_none_is_its_own_error():
    # Before: TypeError: 'NoneType' object is not iterable.
    from apf_mj.errors import ParameterError

    with pytest.raises(ParameterError, match="worlds must be a sequence of world names or "
                                             "files, not NoneType"):
        apf_mj.simulate_batch(None)


def test_a_fleet_run_whose_logs_folder_is_a_file_fails_in_one_line(tmp_path, capsys,
                                                                    monkeypatch):
    # Before: a FileExistsError traceback; a one-robot run said it in one line.
    from apf_mj.cli import common
    from apf_mj.model import fleet_scenes

    world = tmp_path / "corridor.xml"
    world.write_text(fleet_scenes.corridor(0))
    logs = tmp_path / "logs"
    logs.write_text("")
    monkeypatch.setattr(common, "DEFAULT_LOGS", logs)
    assert main(["run", "--world", str(world), "--time-limit", "0.2"]) == 2
    line = one_error(capsys)
    assert f"logs folder {logs}" in line and line.endswith("use --out or --no-record")
    assert logs.read_text() == ""


def test_a_policy_for_a_fleet_names_where_it_came_from(tmp_path, capsys):
    # Before: "robot r1: ..." for a policy given by --method, naming no file or option.
    from apf_mj.model import fleet_scenes

    world = tmp_path / "corridor.xml"
    world.write_text(fleet_scenes.corridor(0))
    assert main(["run", "--world", str(world), *QUICK, "--method", "policy:m.zip"]) == 2
    assert "--method policy:m.zip: a learned policy drives one robot only" in one_error(capsys)


def test_a_gnron_exponent_past_any_use_is_refused(tmp_path, capsys, monkeypatch):
    # Before: n=1e9 made every command NaN at the first update: MuJoCo's warning, a
    # MUJOCO_LOG.TXT in the current folder and a "diverged" run.
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--world", "clutter", *QUICK, "--set", "n=1e9"]) == 2
    assert one_error(capsys).endswith("parameter n must be at most 20 (the paper's is 2), "
                                      "got 1e+09")
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert main(["run", "--world", "clutter", *QUICK, "--set", "n=20"]) == 1  # a timeout
