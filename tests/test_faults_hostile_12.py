"""Hostile input, round twelve: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import one_error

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
