"""escape's carrot through a gap a cell or so wider than the robot: at the gap's middle."""

import math

import numpy as np
import pytest

from apf_mj.nav import escape_step
from apf_mj.nav.drive import DiffDrive
from apf_mj.nav.escape import EscapeController
from apf_mj.nav.escape_params import EscapeParams
from apf_mj.nav.fields import ApfParams
from apf_mj.nav.mapping import OccupancyGrid

RADIUS = 0.2
REACH = RADIUS + 0.15
"""What escape takes for a gap: surfaces within the radius and a cell and a half [m]."""
MIDDLE = -0.004
"""The door's middle [m]: 0.046 m off the nearest cell centres (+-0.05), as in the map-style
office where a 0.4 m robot stalled in a 0.5 m door."""


def _door(width: float = 0.5, wall_x: float = 1.0) -> tuple[OccupancyGrid, np.ndarray]:
    """A wall across x = ``wall_x`` with a door ``width`` wide about y = :data:`MIDDLE`.

    The wall's points run outward from the door, so that each jamb's cell keeps a point of
    its far side as its surface (the last seen in it): the map alone puts the jambs up to a
    cell from where they are. Returns the grid, grown by a 0.15 m disc (a door two cells wide
    is open), and the hits of the scan that saw the jambs.
    """
    grid = OccupancyGrid(0.1, 0.15, np.array([-2.0, -3.0]), np.array([4.0, 3.0]), 0.0)
    low, high = MIDDLE - 0.5 * width, MIDDLE + 0.5 * width
    below = [[wall_x, y] for y in np.arange(low, -2.5, -0.01)]
    above = [[wall_x, y] for y in np.arange(high, 2.5, 0.01)]
    grid.mark(np.array(below + above))
    jambs = np.array([[wall_x, low], [wall_x, high], [np.nan, np.nan]])
    return grid, jambs


def _carrot(grid, hits, position, goal, gap_reach):
    values = np.ma.filled(grid.navigation(goal), np.inf)
    return escape_step.carrot(grid.arrays, values, float(position[0]), float(position[1]),
                              float(goal[0]), float(goal[1]), 1.0, RADIUS, 1.1, gap_reach,
                              hits)


def test_the_carrot_sits_at_the_door_s_middle_not_on_a_cell_centre():
    grid, jambs = _door()
    position, goal = np.array([0.2, 0.0]), np.array([3.0, 0.0])
    found, _, off_y, _ = _carrot(grid, jambs, position, goal, 0.0)
    assert found and abs(off_y - MIDDLE) > 0.04  # on a cell centre, 0.046 m off the middle
    found, cx, cy, _ = _carrot(grid, jambs, position, goal, REACH)
    assert found and cy == pytest.approx(MIDDLE, abs=1e-9)
    assert abs(cx - 1.0) <= 0.1  # the door itself, 0.8 m ahead


def test_close_to_the_door_the_far_carrot_moves_as_the_way_did():
    grid, jambs = _door()
    position, goal = np.array([0.9, 0.05]), np.array([3.0, 0.05])
    _, far_x, far_y, _ = _carrot(grid, jambs, position, goal, 0.0)
    _, cx, cy, _ = _carrot(grid, jambs, position, goal, REACH)
    assert far_x > 1.5 and cx == pytest.approx(far_x)
    assert cy - far_y == pytest.approx(MIDDLE - 0.05)


def test_a_wide_door_and_an_open_side_are_no_gap():
    grid, jambs = _door(width=1.2)
    position, goal = np.array([0.2, 0.0]), np.array([3.0, 0.0])
    assert _carrot(grid, jambs, position, goal, REACH) == _carrot(
        grid, jambs, position, goal, 0.0)
    one_side = OccupancyGrid(0.1, 0.15, np.array([-2.0, -3.0]), np.array([4.0, 3.0]), 0.0)
    one_side.mark(np.array([[x, 0.3] for x in np.arange(0.0, 2.0, 0.02)]))
    assert _carrot(one_side, jambs[2:], position, goal, REACH) == _carrot(
        one_side, jambs[2:], position, goal, 0.0)


@pytest.mark.parametrize("centre", [1, 0])
def test_escape_s_carrot_centres_gaps_as_its_setting_says(centre):
    drive = DiffDrive(wheel_radius=0.05, track_width=0.3, max_wheel_speed=12.0,
                      max_wheel_accel=40.0)
    escape = EscapeController("escape", ApfParams(), drive, RADIUS,
                              escape=EscapeParams(centre_gaps=centre))
    grid, jambs = _door()
    position, goal = np.array([0.2, 0.0]), np.array([3.0, 0.0])
    escape.grid, escape._marks = grid, jambs
    escape._navigation = np.ma.filled(grid.navigation(goal), np.inf)
    escape._planned_at = escape._time = 1.0
    escape._planned_version = grid.version
    carrot, remaining = escape._carrot(position, goal)
    assert carrot is not None and math.isfinite(remaining)
    assert (abs(carrot[1] - MIDDLE) < 1e-9) == bool(centre)


def test_a_rectangle_keeps_to_the_cell_centres_and_a_disc_centres_on_gaps():
    from apf_mj.nav.gaps import gap_reach

    assert gap_reach(1, RADIUS, 0.1, rectangle=False) == pytest.approx(RADIUS + 0.15)
    assert gap_reach(1, RADIUS, 0.1, rectangle=True) == 0.0
    assert gap_reach(0, RADIUS, 0.1, rectangle=False) == 0.0
