"""Hostile input, round eight: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys

import pytest

QUICK = ["--time-limit", "0.2", "--no-record"]


def _command(args: list[str], env: dict[str, str], cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "apf_mj", *args], capture_output=True,
                          text=True, env={**os.environ, **env}, cwd=cwd, timeout=300)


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
    assert lines[0].startswith("apf-mj: error: --camera: camera: no offscreen OpenGL")
    assert said in lines[0] and "{!r}" not in lines[0] and "unset" in lines[0]
    assert list(tmp_path.iterdir()) == []
