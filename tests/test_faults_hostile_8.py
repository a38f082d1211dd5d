"""Hostile input, round eight: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys

import pytest
from conftest import one_error

from apf_mj.cli import main

QUICK = ["--time-limit", "0.2", "--no-record"]


def _command(args: list[str], env: dict[str, str], cwd) -> subprocess.CompletedProcess:
    """``apf-mj ARGS`` with OpenGL's platform chosen by ``env`` alone.

    Not by this process's: a test that rendered before in it imported ``mujoco.egl``, which
    sets ``PYOPENGL_PLATFORM=egl`` here, and a child given that renders with EGL whatever
    ``MUJOCO_GL`` says.
    """
    inherited = {k: v for k, v in os.environ.items()
                 if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    return subprocess.run([sys.executable, "-m", "apf_mj", *args], capture_output=True,
                          text=True, env={**inherited, **env}, cwd=cwd, timeout=300)


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is not None,
                    reason="OSMesa is installed here: MUJOCO_GL=osmesa renders")
@pytest.mark.parametrize(("env", "said"), [
    # Before: "Exception ignored in: <function GLContext.__del__ ...>" and its traceback,
    # then "egl: ... The PYOPENGL_PLATFORM environment variable is set to {!r} ...".
    ({"MUJOCO_GL": "osmesa"}, "MUJOCO_GL=osmesa"),
    ({"PYOPENGL_PLATFORM": "osmesa"}, "PYOPENGL_PLATFORM=osmesa"),
    # Before: the same "{!r}", for EGL and OSMesa both.
    ({"PYOPENGL_PLATFORM": "bogus"}, "PYOPENGL_PLATFORM=bogus"),
])
def test_an_opengl_platform_that_cannot_render_is_one_line(tmp_path, env, said):
    video = tmp_path / "v.mp4"
    done = _command(["run", "--world", "empty", *QUICK, "--video", str(video)], env, tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0].startswith("apf-mj: error: --video: camera: no offscreen OpenGL")
    assert said in lines[0] and "{!r}" not in lines[0] and "unset" in lines[0]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("args", "line"), [
    # Before: "--perception: run setting control_period must be finite, got inf".
    (["--control-rate", "1e-320"],
     "apf-mj: error: --control-rate: run setting control_period must be finite, got inf"),
    # Before: the physics steps written out in full, 303 digits.
    (["--control-rate", "1e-300"],
     "apf-mj: error: --control-rate: control period 1e+300 s is 5e+302 physics steps of "
     "0.002 s; at most 500 are allowed (a control rate of at least 1 Hz)"),
    (["--perception", "radar"],
     "apf-mj: error: --perception: unknown perception 'radar'; known: rangefinder, oracle"),
])
def test_a_run_setting_names_its_own_option(tmp_path, capsys, args, line):
    assert main(["run", "--world", "empty", *QUICK, *args]) == 2
    assert one_error(capsys) == line
    assert list(tmp_path.iterdir()) == []


def test_a_world_that_is_no_regular_file_says_what_it_is(tmp_path, capsys):
    # Before: "no such file, and no built-in world of that name", of files that exist.
    (tmp_path / "a.xml").symlink_to(tmp_path / "b.xml")
    (tmp_path / "b.xml").symlink_to(tmp_path / "a.xml")
    (tmp_path / "gone.xml").symlink_to(tmp_path / "nowhere.xml")
    for world, said in [("/dev/null", "/dev/null: a device, not a regular file"),
                        (str(tmp_path / "a.xml"), "a.xml: a loop of symbolic links"),
                        (str(tmp_path / "gone.xml"),
                         f"gone.xml: a symbolic link to {tmp_path / 'nowhere.xml'}, "
                         "which does not exist")]:
        assert main(["run", "--world", world, *QUICK]) == 2
        assert one_error(capsys).endswith(said)
    assert main(["run", "--world", "empty", "--robot", "/dev/null", *QUICK]) == 2
    assert one_error(capsys).endswith("robot file /dev/null: a device, not a regular file")


def test_a_video_path_that_is_a_folder_says_so(tmp_path, capsys):
    pytest.importorskip("av", reason="PyAV (the render extra) is not installed")
    # Before: "the suffix names no video container", of a folder.
    folder = tmp_path / "videos"
    folder.mkdir()
    assert main(["run", "--world", "empty", *QUICK, "--video", str(folder)]) == 2
    assert one_error(capsys).endswith(
        f"video {folder}: is a folder; give a file in it, such as {folder / 'run.mp4'}")
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("command", [
    ["run", "--world", "empty", *QUICK, "--video"],
    ["world", "random", "--seed", "1", "-o"],
    ["world", "swap", "--seed", "1", "-o"],
])
def test_a_file_output_given_a_folder_s_path_is_refused(tmp_path, capsys, command):
    # Before: the trailing slash was dropped, and "x.mp4/" wrote a file named x.mp4.
    given = f"{tmp_path / 'out.xml'}/"
    assert main([*command, given]) == 2
    assert one_error(capsys).endswith(f"expected a file, got {given!r}, a folder's path")
    assert list(tmp_path.iterdir()) == []
