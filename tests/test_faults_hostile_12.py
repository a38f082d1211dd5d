"""Hostile input, round twelve: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, one_error

from apf_mj.cli import main
from apf_mj.model.resources import default_robot
from apf_mj.nav import jit


def _no_home(monkeypatch: pytest.MonkeyPatch) -> None:
    """A process with no ``HOME`` and no entry in the user database: no ``~``."""
    def nowhere(cls: type) -> Path:
        raise RuntimeError("Could not determine home directory.")

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setattr(Path, "home", classmethod(nowhere))


def test_a_process_with_no_home_keeps_its_kernels_next_to_the_package(tmp_path, monkeypatch):
    # Before: Path.home() raised RuntimeError, a traceback, though the package's own folder
    # was writable (a container run under a user id the user database does not list).
    _no_home(monkeypatch)
    monkeypatch.setattr(jit, "_PACKAGE", tmp_path)
    assert jit.cache_folder() == tmp_path / "__pycache__" / f"kernels-{jit.sources_digest()}"


def test_a_process_with_no_home_and_a_read_only_package_has_no_cache(tmp_path, monkeypatch):
    _no_home(monkeypatch)
    blocked = tmp_path / "file"
    blocked.write_text("")
    monkeypatch.setattr(jit, "_PACKAGE", blocked)  # a file: no __pycache__ can go in it
    assert jit.cache_folder() is None  # the kernels compile in every process, as said then


def test_xdg_cache_home_is_used_without_asking_for_a_home(tmp_path, monkeypatch):
    _no_home(monkeypatch)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    blocked = tmp_path / "file"
    blocked.write_text("")
    monkeypatch.setattr(jit, "_PACKAGE", blocked)
    assert jit.cache_folder() == tmp_path / "xdg" / "apf_mj" / f"kernels-{jit.sources_digest()}"


@pytest.mark.parametrize(("old", "new", "said"), [
    (' cutoff="5"', ' cutoff="-1"', "negative cutoff in sensor Element name 'ray_00'"),
    # Every part massless (the wheels' class too): the chassis has no mass to move.
    (r'mass="[0-9.]+"', 'mass="0"', "mass and inertia of moving bodies must be larger than"),
    ('<body name="left_wheel"', '<body name="extra" pos="0.3 0 0.3"><freejoint/>'
     '<geom type="sphere" size="0.02" mass="0.01"/></body><body name="left_wheel"',
     "free joint can only be used on top level Element name 'extra'"),
])
def test_a_fault_of_the_robot_file_alone_names_the_robot_file(tmp_path, capsys, old, new, said):
    # Before: "world file .../empty.xml: Error: ... Element name 'robot/ray_00', ... line 90",
    # the world named for the robot's fault, with a line of the robot file.
    source = default_robot().read_text()
    assert re.search(old, source)
    robot = tmp_path / "robot.xml"
    robot.write_text(re.sub(old, new, source))
    assert main(["run", "--world", "empty", "--robot", str(robot), "--no-record"]) == 2
    line = one_error(capsys)
    assert line.startswith(f"apf-mj: error: robot file {robot}: Error: ")
    assert said in line and "robot/" not in line


def test_perf_refuses_long_without_scaling(capsys):
    # Before: the whole benchmark ran (a minute of a shared machine) and --long did nothing.
    assert main(["perf", "--long", "5"]) == 2
    assert one_error(capsys) == ("apf-mj: error: --long is the length of --scaling's long run; "
                                 "add --scaling, or drop --long")


def _script(name: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, str(REPO / "benchmarks" / name), *args], cwd=cwd,
                          capture_output=True, text=True, env=env, timeout=300)


EMPTY = str(REPO / "models" / "worlds" / "empty.xml")


@pytest.mark.parametrize(("name", "args", "said"), [
    # Before, each a traceback: ValueError from int() or float(), an AssertionError (a
    # negative count of movers), KeyError (a configuration or world of no such name),
    # ValueError from dict() or from unpacking (NAME=VALUE without its '='),
    # IsADirectoryError once every run was done (--json a folder).
    ("mover_cost.py", ["--counts", "a"], "argument --counts: expected a whole number, got 'a'"),
    ("mover_cost.py", ["--counts", "-5"], "argument --counts: expected a whole number >= 0, "
                                          "got -5"),
    ("mover_cost.py", ["--counts", "0,,10"], "argument --counts: expected values joined by "
                                             "commas, got '0,,10'"),
    ("tracking_range.py", ["--ranges", "a"], "argument --ranges: expected a number, got 'a'"),
    ("movers_nav.py", ["--configs", "nope"], "argument --configs: unknown configuration 'nope'"),
    ("movers_nav.py", ["--set", "eta"], "argument --set: expected NAME=VALUE, got 'eta'"),
    ("movers_nav.py", ["--json", "/tmp"], "--json /tmp: is a folder"),
    ("collision_causes.py", [EMPTY, "--set", "eta"], "argument --set: expected NAME=VALUE, "
                                                     "got 'eta'"),
    ("collision_causes.py", [EMPTY, "--set", "eta=abc"], "--set: parameter eta must be a "
                                                         "number, got 'abc'"),
    ("tracker_quality.py", ["--drive", "eta"], "argument --drive: expected NAME=VALUE, got "
                                               "'eta'"),
    ("tracker_quality.py", ["--worlds", "a"], "argument --worlds: expected a whole number, got "
                                              "'a'"),
    # Before: nothing run, exit 0 (an index past the suite's end was skipped without a word).
    ("tracker_quality.py", ["--suite", EMPTY, "--worlds", "0,1"],
     f"--worlds: 1: not an index of suite {EMPTY} (1 worlds, 0 to 0)"),
    ("recording_overhead.py", ["--world", "nope"], "world file nope: no such file, and no "
                                                   "built-in world of that name"),
    # Before: a worker's KeyError traceback, then "a worker failed"; a missing program, a
    # FileNotFoundError traceback; --duration nan, a worker's ParameterError traceback.
    ("recording_in_turns.py", ["--against", sys.executable, "--world", "nope"],
     "--world nope: not a built-in world"),
    ("recording_in_turns.py", ["--against", "/nonexistent/python"],
     "--against /nonexistent/python: no such program; give the other checkout's python"),
    ("recording_in_turns.py", ["--against", sys.executable, "--duration", "nan"],
     "argument --duration: expected a finite number > 0, got 'nan'"),
])
def test_the_benchmark_scripts_list_and_assignment_options_are_one_line(tmp_path, name, args,
                                                                         said):
    done = _script(name, *args, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith(f"{name}: error: {said}") and done.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_mover_cost_measures_the_movers_update_of_one_robot(tmp_path):
    # Before: ValueError (cannot reshape array of size 1 into shape (2)) at the first call:
    # the script still called MovingWorld.period with x and y, not the robots' positions.
    done = _script("mover_cost.py", "--counts", "1", "--repeats", "1", "--duration", "0.1",
                   "--calls", "1", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "| 1 | person |" in done.stdout and "| 1 | curve |" in done.stdout


@pytest.mark.parametrize("fleet", [False, True])
@pytest.mark.parametrize(("extra", "names"), [
    # Before, one robot: "robot has no actuator named 'left_wheel'; its actuators: none", the
    # file's first body attached in place of the robot; a fleet's said so naming no file.
    ("first", "'first', 'chassis'"),
    # Before: ran, the second body and whatever it held left out without a word.
    ("last", "'chassis', 'second'"),
])
def test_a_robot_file_of_two_bodies_at_its_top_is_refused(tmp_path, capsys, fleet, extra,
                                                          names):
    body = '<body name="{}" pos="1 0 0.1"><geom type="sphere" size="0.05"/></body>'
    source = default_robot().read_text()
    source = (source.replace("<worldbody>", "<worldbody>" + body.format("first"), 1)
              if extra == "first" else
              source.replace("</worldbody>", body.format("second") + "</worldbody>", 1))
    robot = tmp_path / "robot.xml"
    robot.write_text(source)
    world = "empty"
    if fleet:
        assert main(["world", "swap", "-o", str(tmp_path / "swap.xml")]) == 0
        capsys.readouterr()  # what the world command said of its file
        world = str(tmp_path / "swap.xml")
    assert main(["run", "--world", world, "--robot", str(robot), "--no-record"]) == 2
    line = one_error(capsys)
    assert line.endswith(f"robot file {robot}: 2 bodies at its top level ({names}); a robot is "
                         "one body, its root, with every other part inside it")
    assert not fleet or f"world file {world}: robot 'r1': " in line


def test_a_video_without_pyav_says_what_to_install_once(tmp_path, capsys, monkeypatch):
    # Before: "--video: --video needs PyAV: ...", the option named twice.
    monkeypatch.setitem(sys.modules, "av", None)  # import av: ImportError
    assert main(["run", "--world", "empty", "--time-limit", "0.1", "--no-record", "--video",
                 str(tmp_path / "v.mp4")]) == 2
    assert one_error(capsys) == ("apf-mj: error: --video: video files need PyAV: pip install "
                                 "'apf-mj[render]'")
    assert list(tmp_path.iterdir()) == []


def test_a_mover_text_naming_a_body_that_is_not_mocap_says_so(tmp_path, capsys):
    # Before: "names no mocap body", of a body that is there but lacks mocap="true".
    world = tmp_path / "dyn.xml"
    assert main(["world", "dynabarn", "-o", str(world)]) == 0
    capsys.readouterr()
    source = world.read_text()
    assert '<body name="mover_00" mocap="true"' in source
    world.write_text(source.replace('<body name="mover_00" mocap="true"',
                                    '<body name="mover_00"'))
    assert main(["run", "--world", str(world), "--no-record"]) == 2
    assert one_error(capsys).startswith(
        f"apf-mj: error: world file {world}: custom text apf_mj:mover:mover_00 names a body "
        'that is not mocap: a mover is a body of the worldbody with mocap="true" (mocap '
        "bodies: mover_01")


def test_a_world_asking_for_a_huge_offscreen_buffer_still_renders_its_video(tmp_path, capsys,
                                                                             write_world):
    # Before: mujoco.FatalError (Offscreen framebuffer is not complete), a traceback: the
    # renderer took the world's offwidth/offheight, 100000 px a side, for its buffer.
    pytest.importorskip("av")
    world = write_world()
    world.write_text(world.read_text().replace(
        "<worldbody>", '<visual><global offwidth="100000" offheight="100000"/></visual>'
                       "<worldbody>", 1))
    video = tmp_path / "v.mp4"
    assert main(["run", "--world", str(world), "--time-limit", "0.1", "--no-record",
                 "--video", str(video)]) == 1
    assert "apf-mj: video " in capsys.readouterr().err
    assert video.stat().st_size > 0 and not list(tmp_path.glob("*.partial"))


def test_mujoco_s_own_warning_is_one_line_on_stderr_and_leaves_no_log_file(tmp_path, capsys):
    # Before: "WARNING: Nan, Inf or huge value in QACC ..." and a blank line on stdout, in
    # the middle of --json's output, and a MUJOCO_LOG.TXT left in the current folder.
    source = default_robot().read_text()
    wheel = '<velocity kv="1.0" ctrlrange="-20 20" forcerange="-2 2"/>'
    assert wheel in source
    robot = tmp_path / "stiff.xml"  # a gain past any use, its force unbounded: NaN at once
    robot.write_text(source.replace(wheel, '<velocity kv="1e9" ctrlrange="-20 20"/>'))
    assert main(["run", "--world", "empty", "--robot", str(robot), "--no-record",
                 "--json"]) == 1
    captured = capsys.readouterr()
    assert json.loads(captured.out)["status"] == "diverged"
    lines = [line for line in captured.err.splitlines() if not line.startswith("apf-mj: comp")]
    assert lines == ["apf-mj: warning: MuJoCo: Nan, Inf or huge value in QACC at DOF 4. The "
                     "simulation is unstable. Time = 0.0000."]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["stiff.xml"]


def test_a_warning_handler_of_the_program_s_own_is_kept(monkeypatch):
    import mujoco

    from apf_mj.model import mujoco_log

    def own(text: str) -> None:
        pass

    monkeypatch.setattr(mujoco, "get_mju_user_warning", lambda: own)
    monkeypatch.setattr(mujoco, "set_mju_user_warning", lambda handler: pytest.fail("replaced"))
    mujoco_log.install()


@pytest.mark.parametrize(("function", "said"), [
    # Before: NumPy's repr of the array, over three lines.
    ("numpy:zeros_like", "the policy answered an array of shape (41,) (float32), not two "
                         "numbers (v, omega)"),
    ("builtins:len", "the policy answered 41, not two numbers (v, omega)"),
])
def test_a_policy_s_answer_of_no_use_is_said_in_one_line(capsys, function, said):
    assert main(["run", "--world", "empty", "--time-limit", "0.1", "--no-record", "--method",
                 f"policy:{function}"]) == 2
    assert one_error(capsys) == f"apf-mj: error: method policy:{function}: {said}"


@pytest.mark.parametrize(("args", "said"), [
    # Before, each: the error over two lines, broken where the name held its line break.
    (["run", "--world", "a\nb.xml", "--no-record"], "world file a\\nb.xml: no such file"),
    (["run", "--world", "empty", "--out", "nowhere/a\nb.mcap"],
     "--out nowhere/a\\nb.mcap: folder nowhere does not exist"),
    (["bench", "--suite", "x\x1b[2Jy"], "--suite x\\x1b[2Jy: not a suite"),
])
def test_a_name_with_a_line_break_or_an_escape_is_said_escaped_in_one_line(capsys, args,
                                                                           said):
    assert main(args) == 2
    assert one_error(capsys).startswith(f"apf-mj: error: {said}")


def test_a_warning_with_a_control_character_is_one_printable_line(capsys):
    import warnings

    from apf_mj.cli.main import guarded

    def body() -> int:
        warnings.warn("mover 'a\x1b[31m'\nis slow", RuntimeWarning, stacklevel=1)
        return 0

    assert guarded(body) == 0
    assert capsys.readouterr().err == "apf-mj: warning: mover 'a\\x1b[31m' is slow\n"


def test_an_egl_device_that_is_no_number_names_its_variable(monkeypatch):
    # Before: "egl: invalid literal for int() with base 10: 'abc'", naming no variable.
    from apf_mj.record import opengl

    monkeypatch.setenv("MUJOCO_EGL_DEVICE_ID", "abc")
    said = opengl._why(ValueError("invalid literal for int() with base 10: 'abc'"))
    assert said == ("MUJOCO_EGL_DEVICE_ID=abc: not a whole number; unset it, or give the number "
                    "of an EGL device (from 0)")
    monkeypatch.delenv("MUJOCO_EGL_DEVICE_ID")
    assert opengl._why(ValueError("invalid literal for int() with base 10: 'x'")).startswith(
        "invalid literal")  # another int() of a backend's: said as it is


def test_a_camera_rate_past_the_control_rate_the_physics_allows_is_refused(tmp_path, capsys):
    # Before: accepted, checked against the 700 Hz asked; the controller ran at 500 Hz (one
    # physics step of 2 ms), so the video said 700 frames per second of 500, and played fast.
    video = tmp_path / "v.mp4"
    assert main(["run", "--world", "empty", "--time-limit", "0.1", "--no-record",
                 "--control-rate", "700", "--camera-rate", "700", "--video", str(video)]) == 2
    assert one_error(capsys) == ("apf-mj: error: --camera-rate 700: from 0.01 Hz to the "
                                 "control rate, 500 Hz (a frame is rendered at a controller "
                                 "update at most)")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("args", "said"), [
    # Before, each: the world written, the option ignored without a word.
    (["--mover-speed", "1"], "--mover-speed paces --movers; add --movers N, or drop "
                             "--mover-speed"),
    (["--layout", "maze", "--density", "0.3"], "--density is the share of scattered "
                                               "obstacles; --layout maze has walls and "
                                               "furniture instead: drop --density"),
])
def test_world_random_refuses_an_option_of_a_part_left_off(tmp_path, capsys, args, said):
    assert main(["world", "random", *args, "-o", str(tmp_path / "w.xml")]) == 2
    assert one_error(capsys) == f"apf-mj: error: {said}"
    assert list(tmp_path.iterdir()) == []
