"""Shared helpers: paths to the shipped models and tiny inline MJCF."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from apf_mj.model.resources import builtin_worlds, default_robot, models_dir
from apf_mj.nav.mapping import OccupancyGrid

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


def mapped_grid(rng: np.random.Generator, comfort: float = 0.4):
    """A grid with random walls and posts seen, and its navigation function to a free goal."""
    grid = OccupancyGrid(0.1, 0.25, np.array([-4.0, -4.0]), np.array([4.0, 4.0]), comfort)
    walls = []
    for _ in range(rng.integers(2, 6)):
        start = rng.uniform(-4, 4, 2)
        end = start + rng.normal(0, 2.5, 2)
        walls.append(start + np.linspace(0, 1, 60)[:, None] * (end - start))
    grid.mark(np.concatenate(walls + [rng.uniform(-4, 4, (rng.integers(0, 30), 2))]))
    free = np.flatnonzero(~grid.blocked.ravel())
    goal = grid.centre(np.unravel_index(rng.choice(free), grid.shape))
    return grid, np.ma.filled(grid.navigation(goal), np.inf)


def one_error(capsys) -> str:
    """The one error line a refused command printed on stderr, with nothing on stdout."""
    captured = capsys.readouterr()
    # The note that a method's kernels compile now comes before any run of it, bad or not.
    lines = [line for line in captured.err.strip().splitlines()
             if not line.startswith("apf-mj: compiling")]
    assert len(lines) == 1 and lines[0].startswith("apf-mj: error: "), captured.err
    assert captured.out == ""
    return lines[0]
