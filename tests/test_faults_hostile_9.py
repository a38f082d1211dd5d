"""Hostile input, round nine: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys

import pytest
from conftest import one_error

from apf_mj.cli import main

QUICK = ["--time-limit", "0.2", "--no-record"]


@pytest.mark.parametrize("tail", [b"", b"\x00" * 7, b"\xff" * 300])
def test_recover_of_a_file_with_nothing_to_salvage_fails_and_writes_nothing(tmp_path, capsys,
                                                                          tail):
    # Before: "0 messages on 0 topics (... was torn; salvaged 0 complete chunks)", exit 0,
    # and an empty recording written as if something had been saved.
    source, target = tmp_path / "torn.mcap", tmp_path / "fixed.mcap"
    source.write_bytes(b"\x89MCAP0\r\n" + tail)
    assert main(["recover", str(source), str(target)]) == 2
    line = one_error(capsys)
    assert line.startswith(f"apf-mj: error: recording {source}: nothing to salvage: ")
    assert line.endswith("no complete chunk holds a message, so nothing was written")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["torn.mcap"]


WORLD = """<mujoco><worldbody><geom name="floor" type="plane" size="8 8 .1"/>
<site name="start" pos="0 0 0"/><site name="goal" pos="{goal} 0 0"/>{body}</worldbody>
{custom}</mujoco>"""


def _world(tmp_path, goal: float = 3.0, body: str = "", custom: str = ""):
    path = tmp_path / "world.xml"
    path.write_text(WORLD.format(goal=goal, body=body, custom=custom))
    return path


@pytest.mark.parametrize(("args", "said"), [
    # Before: a 50 s run toward (50, 0), 42 m past the floor's edge, ended "timeout", exit 1.
    (["--goal", "50,0"],
     "--goal: world file {w}: the goal (50, 0) is off the floor: no colliding floor within "
     "0.05 m below it; the robot could never stand there"),
    (["--goal", "-8.2,7"], "--goal: world file {w}: the goal (-8.2, 7) is off the floor"),
    # Before: the same words, but not which option was at fault.
    (["--start", "0,30,0"],
     "--start: world file {w}: nothing holds the robot up at the start (0, 30)"),
])
def test_a_start_or_goal_given_off_the_floor_names_its_option(tmp_path, capsys, args, said):
    world = _world(tmp_path)
    assert main(["run", "--world", str(world), *QUICK, *args]) == 2
    assert one_error(capsys).startswith("apf-mj: error: " + said.format(w=world))


def test_a_goal_site_off_the_floor_is_refused_and_one_at_its_edge_runs(tmp_path, capsys):
    assert main(["run", "--world", str(_world(tmp_path, goal=9.0)), *QUICK]) == 2
    assert one_error(capsys).endswith(
        "world.xml: goal site: the goal (9, 0) is off the floor: no colliding floor within "
        "0.05 m below it; the robot could never stand there")
    assert main(["run", "--world", str(_world(tmp_path, goal=7.9)), *QUICK]) == 1


def test_a_fleet_robot_s_goal_off_the_floor_names_the_robot(tmp_path, capsys):
    custom = ('<custom><text name="apf_mj:robot:r1" data="start=-2,0,0 goal=2,20"/>'
              '<text name="apf_mj:robot:r2" data="start=2,0,3.14 goal=-2,0"/></custom>')
    world = tmp_path / "fleet.xml"
    world.write_text(WORLD.format(goal=3, body="", custom=custom).replace(
        '<site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>', ""))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    assert one_error(capsys).endswith(
        "fleet.xml: robot 'r1': the goal (2, 20) is off the floor: no colliding floor within "
        "0.05 m below it; the robot could never stand there")


def test_a_goal_from_a_viewer_off_the_floor_is_refused():
    from apf_mj.errors import PlacementError
    from apf_mj.model.resources import builtin_worlds, robot_path
    from apf_mj.model.world import check_goal, load_scenario

    scenario = load_scenario(builtin_worlds()["empty"], robot_path("diffbot"))
    # The robot stands on the floor here: its own geoms are looked through, not refused.
    assert check_goal(scenario, scenario.start.xy).tolist() == scenario.start.xy.tolist()
    with pytest.raises(PlacementError, match=r"the goal \(50, 0\) is off the floor"):
        check_goal(scenario, (50.0, 0.0))


WALL = '<geom name="wall" type="box" pos="0 3 0.5" size="2 0.12 0.5"/>'
CART = '<body name="cart" mocap="true" pos="0 2 0.31"><geom type="box" size="0.3 0.3 0.3"/></body>'


def _mover(data: str) -> str:
    return f'<custom><text name="apf_mj:mover:cart" data="{data}"/></custom>'


@pytest.mark.parametrize(("data", "where"), [
    # Before: the cart drove through the wall (a mocap body collides with nothing static).
    ("motion=path speeds=1 mode=bounce points=-1,2;1,4", "(-0.09, 2.91)"),
    # Round the wall's end and back through it: the segment that closes the loop counts.
    ("motion=path speeds=1 mode=loop points=1,2;3,2;3,4;1,4", "(1.00, 3.10)"),
])
def test_a_path_mover_through_a_wall_is_refused_naming_where(tmp_path, capsys, data, where):
    world = _world(tmp_path, body=WALL + CART, custom=_mover(data))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    assert one_error(capsys).endswith(
        f"world.xml: mover 'cart': its path runs through obstacle 'wall' at {where}; nothing "
        "stops a path mover, so give it points whose segments clear the obstacles")


@pytest.mark.parametrize("data", [
    "motion=path speeds=1 mode=bounce points=-1,2;1,2",  # beside the wall
    "motion=path speeds=1 mode=bounce points=-3,2;-3,4",  # past its end
    "motion=path speeds=1 mode=bounce points=1,2;3,2;3,4;1,4",  # round it, and back so
    # A curve may: the generator's DynaBARN-like curves are documented to (world random).
    "motion=curve speeds=1 points=-1,2;0,4;1,2",
    # A person is turned by the walls.
    "motion=person speeds=1 mode=bounce points=0,2;0,4",
])
def test_a_mover_clear_of_the_walls_or_turned_by_them_still_runs(tmp_path, data):
    world = _world(tmp_path, body=WALL + CART.replace('"0.3 0.3 0.3"', '"0.2 0.2 0.3"'),
                   custom=_mover(data))
    assert main(["run", "--world", str(world), *QUICK]) == 1


FALLBACK = """
import os, sys
from apf_mj.errors import InputError
from apf_mj.record import opengl
opengl.osmesa_installed = lambda: True  # as where it is: EGL may fall back to it
try:
    print(opengl.context(64, 48)[0])
except InputError as exc:
    print(exc)
print(os.environ.get("PYOPENGL_PLATFORM"), "mujoco.egl" in sys.modules)
"""


def _child(code: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    """``python -c CODE`` with OpenGL's platform chosen by ``env`` alone (not this process)."""
    inherited = {k: v for k, v in os.environ.items()
                 if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "MUJOCO_EGL_DEVICE_ID")}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**inherited, **env}, timeout=300)


def test_an_egl_that_fails_leaves_osmesa_free_to_be_tried():
    # Before: EGL was tried in this process, which bound PyOpenGL to EGL for good, and OSMesa
    # said "OpenGL is bound to PYOPENGL_PLATFORM=egl", though OSMesa was there to fall back to.
    done = _child(FALLBACK, {"MUJOCO_EGL_DEVICE_ID": "99"})
    said, platform = done.stdout.strip().splitlines()
    assert said.startswith("camera: no offscreen OpenGL (egl: The MUJOCO_EGL_DEVICE_ID "
                           "environment variable must be an integer"), done.stderr
    assert "osmesa: " in said and "bound to PYOPENGL_PLATFORM=egl" not in said
    assert platform == "osmesa False"  # EGL was tried in a child only; OSMesa here


@pytest.mark.skipif(ctypes.util.find_library("EGL") is None, reason="no EGL library here")
def test_egl_tried_in_a_child_says_why_it_fails():
    done = _child("from apf_mj.record.opengl import egl_fails\nprint(egl_fails())",
                  {"MUJOCO_EGL_DEVICE_ID": "x"})
    assert done.stdout.strip() == ("MUJOCO_EGL_DEVICE_ID=x: not a whole number; unset it, or "
                                   "give the number of an EGL device (from 0)"), done.stderr


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is not None,
                    reason="OSMesa is installed here: EGL falls back to it")
def test_a_failed_egl_with_no_osmesa_says_osmesa_is_missing(tmp_path):
    # Before: "osmesa: OpenGL is bound to PYOPENGL_PLATFORM=egl", which no user had set.
    video = tmp_path / "v.mp4"
    done = subprocess.run([sys.executable, "-m", "apf_mj", "run", "--world", "empty", *QUICK,
                           "--video", str(video)], capture_output=True, text=True, cwd=tmp_path,
                          env={**{k: v for k, v in os.environ.items()
                                  if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")},
                               "MUJOCO_EGL_DEVICE_ID": "99"}, timeout=300)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0].startswith("apf-mj: error: --video: camera: no offscreen OpenGL (egl: "
                               "The MUJOCO_EGL_DEVICE_ID environment variable")
    assert lines[0].endswith("osmesa: the OSMesa library is not installed)")
    assert list(tmp_path.iterdir()) == []


def test_a_sweep_of_more_runs_than_can_be_planned_is_refused_at_once(tmp_path, capsys):
    # Before: the plan of 3 x 99,999,999 runs was built in memory, for as long as it took.
    out = tmp_path / "sweep"
    assert main(["sweep", "--suite", "empty", "--grid", "eta=1,2", "--seeds", "99999999",
                 "--jobs", "1", "--out", str(out)]) == 2
    assert one_error(capsys) == (
        "apf-mj: error: sweep: 1 worlds x 2 parameter sets x 3 methods x 99,999,999 seeds = "
        "599,999,994 runs; at most 1,000,000 are planned at once")
    # Nor a grid whose combinations alone are too many: counted, never made.
    grids = [arg for name in ("eta", "k", "rho0", "d", "n", "d_goal", "d_obstacle")
             for arg in ("--grid", f"{name}=" + ",".join(f"{v / 10:g}" for v in range(1, 8)))]
    assert main(["sweep", "--suite", "empty", *grids, "--jobs", "1", "--out", str(out)]) == 2
    assert "= 2,470,629 runs; at most 1,000,000" in one_error(capsys)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("change", "said"), [
    # Before: a traceback-free line that named no file: "parameter eta must be a number".
    ({"grid": {"eta": "x"}}, "grid eta must be a list of numbers, got 'x'"),
    ({"base": {"eta": -5}}, "parameter eta must be > 0, got -5.0"),
    # Before: the sweep ran, every run an error record, and exit 0.
    ({"methods": ["nosuch"]}, "unknown method 'nosuch'; known: classic, modified, escape, "
                              "policy:PATH.zip, policy:MODULE:FUNCTION"),
    # Before: 0 runs, and a report of nothing, exit 0.
    ({"seeds": 0}, "0 seeds and 3 methods: give at least 1 of each"),
    # Before: "run setting time_limit must be > 0, got -1.0", naming no file.
    ({"time_limit": -1}, "run setting time_limit must be > 0, got -1.0"),
    ({"grid": None}, "no 'grid' key"),
])
def test_a_sweep_plan_edited_wrong_is_refused_naming_its_file(tmp_path, capsys, change, said):
    import json

    from apf_mj.bench.sweep import Grid, Plan
    from apf_mj.model.resources import builtin_worlds, robot_path

    plan = Plan((builtin_worlds()["empty"],), robot_path("diffbot"),
                ("classic", "modified", "escape"), Grid((("eta", (1.0,)),)))
    data = {**plan.to_dict(), **change}
    if change.get("grid", 0) is None:
        del data["grid"]
    (tmp_path / "sweep.json").write_text(json.dumps(data))
    assert main(["sweep", "--resume", str(tmp_path), "--jobs", "1"]) == 2
    assert one_error(capsys) == (f"apf-mj: error: --resume: {tmp_path / 'sweep.json'}: not a "
                                 f"sweep plan ({said})")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.json"]


def test_bench_barn_given_the_dataset_s_root_names_its_worlds_folder(tmp_path, capsys):
    # Before: "no world_I.world files in it", of the folder that holds BARN's worlds/.
    (tmp_path / "path_files").mkdir()
    (tmp_path / "worlds").mkdir()
    (tmp_path / "worlds" / "world_0.world").write_text("<sdf><world name='w'/></sdf>")
    out = tmp_path / "bench"
    assert main(["bench", "barn", str(tmp_path), "--jobs", "1", "--out", str(out)]) == 2
    assert one_error(capsys) == (f"apf-mj: error: bench barn {tmp_path}: no world_I.world "
                                 f"files in it; {tmp_path / 'worlds'} has them: give that folder")
    assert not out.exists()


SDF = """<sdf version="1.6"><world name="w"><model name="m"><static>true</static>
<link name="l"><collision name="c"><geometry><box><size>1 1 1</size></box></geometry>
</collision><pose>2 0 0.5 0 0 0</pose></link></model></world></sdf>"""


def test_import_sdf_refuses_a_pose_beyond_any_world(tmp_path, capsys):
    # Before: written, exit 0; every run of it then refused the goal site.
    (tmp_path / "w.sdf").write_text(SDF)
    out = tmp_path / "w.xml"
    assert main(["world", "import-sdf", str(tmp_path / "w.sdf"), "-o", str(out),
                 "--start", "0,0,0", "--goal", "1e9,0"]) == 2
    assert one_error(capsys) == ("apf-mj: error: --goal: goal (1e+09, 0) must be finite and "
                                 "within 10000 m of the origin")
    assert not out.exists()


def test_import_sdf_lays_a_floor_under_a_start_and_goal_past_its_usual_one(tmp_path, capsys):
    # Before: a 50 m floor whatever the poses: the goal (60, 0) was off it, and every run of
    # the world written (exit 0) was refused.
    (tmp_path / "w.sdf").write_text(SDF)
    out = tmp_path / "w.xml"
    assert main(["world", "import-sdf", str(tmp_path / "w.sdf"), "-o", str(out),
                 "--start", "0,-70,0", "--goal", "60,0"]) == 0
    capsys.readouterr()
    assert 'size="71 71 0.05"' in out.read_text()
    assert main(["run", "--world", str(out), *QUICK]) == 1


@pytest.mark.parametrize("points", ["0,3;1e-300,3", "0,3;0.0005,3;0,3.0005"])
def test_a_route_too_short_to_have_a_length_is_refused(tmp_path, capsys, points):
    # Before: its length rounded to 0, a RuntimeWarning ("invalid value encountered in
    # remainder") and the mover put at (nan, nan): "the robot collides with obstacle 'cart'".
    world = _world(tmp_path, body=CART.replace('pos="0 2', 'pos="0 3'),
                   custom=_mover(f"motion=path speeds=1 points={points}"))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    assert one_error(capsys).endswith(
        "world.xml: mover 'cart': motion path needs points that are not all the same (some "
        "0.001 m apart at least)")


LONG = "a" * 300  # one name past the 255 bytes a Linux file system allows


@pytest.mark.parametrize("command", [
    ["run", "--world", f"{LONG}.xml", *QUICK],
    ["run", "--world", "empty", "--robot", f"{LONG}.xml", *QUICK],
    ["run", "--world", "empty", "--profile", f"{LONG}.toml", *QUICK],
    ["run", "--world", "empty", *QUICK, "--video", f"{LONG}.mp4"],
    ["info", f"{LONG}.mcap"],
    ["world", "random", "--seed", "1", "-o", f"{LONG}.xml"],
    ["world", "random", "--seed", "1", "--count", "2", "-o", LONG],
    ["world", "import-sdf", f"{LONG}.sdf", "-o", "x.xml"],
    ["bench", "--suite", "empty", "--jobs", "1", "--out", LONG],
])
def test_a_name_too_long_for_the_file_system_is_one_line(tmp_path, capsys, command):
    # Before: a traceback ending "OSError: [Errno 36] File name too long", exit 1.
    if "--video" in command:
        pytest.importorskip("av", reason="PyAV (the render extra) is not installed")
    assert main(command) == 2
    line = one_error(capsys)
    assert LONG in line and line.endswith(
        ": the path is too long for the file system (a name in it over 255 bytes, or the "
        "whole over 4096)")
    assert list(tmp_path.iterdir()) == []


def test_world_random_count_into_a_folder_it_cannot_make_is_one_line(tmp_path, capsys):
    # Before: a FileNotFoundError traceback from mkdir, exit 1.
    assert main(["world", "random", "--seed", "1", "--count", "2", "-o", "/proc/worlds"]) == 2
    assert one_error(capsys) == ("apf-mj: error: -o /proc/worlds: cannot be created (No such "
                                 "file or directory)")


def test_a_nan_names_the_element_that_holds_it_whatever_the_layout(tmp_path, capsys):
    # Before: "mujoco 'goal' has euler='0 0 nan'": the first tag and the last name of the line.
    world = tmp_path / "one_line.xml"
    world.write_text(WORLD.format(goal=3, custom="", body=(
        '<geom name="crate" type="box" size="1 1 1" pos="1.5 0 1" euler="0 0 nan"/>'
    )).replace("\n", ""))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    assert one_error(capsys).endswith(
        "one_line.xml: geom 'crate' has euler='0 0 nan' (line 1): a NaN; every number must "
        "be finite")
    # A tag over several lines is one element, its line the attribute's.
    world.write_text(WORLD.format(goal=3, custom="", body=(
        '<geom name="post"\n  type="cylinder"\n  size="0.1 nan"/>')))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    assert one_error(capsys).endswith("geom 'post' has size='0.1 nan' (line 4): a NaN; every "
                                      "number must be finite")


def test_an_include_of_a_folder_is_one_line(tmp_path, capsys):
    # Before: MuJoCo's "WARNING: File size over 2GB is not supported. File: '...'", a blank
    # line, then "XML Error: Empty file '...'": three lines, of a folder that is not empty.
    (tmp_path / "parts").mkdir()
    world = tmp_path / "world.xml"
    world.write_text(WORLD.format(goal=3, body="", custom='<include file="parts"/>'))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    assert one_error(capsys).endswith(
        f'world.xml: <include file="parts">: {tmp_path / "parts"} is a folder, not an MJCF file')
