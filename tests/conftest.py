"""Shared helpers: paths to the shipped models and tiny inline MJCF."""

from __future__ import annotations

from pathlib import Path

import pytest

from apf_mj.model.resources import builtin_worlds, default_robot, models_dir

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def robot_path() -> Path:
    return default_robot()


@pytest.fixture
def worlds() -> dict[str, Path]:
    return builtin_worlds()


@pytest.fixture
def models() -> Path:
    return models_dir()


def world_xml(body: str, start: str = '<site name="start" pos="0 0 0"/>',
              goal: str = '<site name="goal" pos="4 0 0"/>') -> str:
    """A minimal world: a floor, the given obstacles, start and goal sites."""
    return f"""<mujoco model="test">
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.05"/>
    {start}
    {goal}
    {body}
  </worldbody>
</mujoco>
"""


@pytest.fixture
def write_world(tmp_path: Path):
    """Write a minimal world file and return its path."""

    def write(body: str = "", name: str = "world.xml", **sites: str) -> Path:
        path = tmp_path / name
        path.write_text(world_xml(body, **sites))
        return path

    return write


@pytest.fixture(autouse=True)
def _work_in_a_temporary_folder(tmp_path, monkeypatch):
    """Runs record into ./logs by default: keep every test's output out of the checkout."""
    monkeypatch.chdir(tmp_path)
