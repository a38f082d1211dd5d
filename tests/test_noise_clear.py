"""``noise_clear``: under range noise, a short return's cell in front of a wall opens again."""

import numpy as np
import pytest

from apf_mj.nav import grid_scan
from apf_mj.nav.drive import DiffDrive
from apf_mj.nav.escape import EscapeController
from apf_mj.nav.escape_params import EscapeParams
from apf_mj.nav.fields import ApfParams
from apf_mj.nav.mapping import HIT, OccupancyGrid
from apf_mj.nav.perception import Percept

SIGMA = 0.02
FACE = 1.054
"""A wall's face at x = FACE [m]: 0.046 m (2.3 sigma) past the cell boundary at x = 1.0, so a
return short by the noise lands in the cell in front of it now and then."""


def _noisy_wall(clear: bool, seed: int) -> tuple[int, int]:
    """Occupied cells in the column in front of the wall's face and in the face's own column.

    A 360-ray scan from a robot swaying 0.3 m along the wall 1 m away, 300 times, with
    Gaussian range noise of :data:`SIGMA`; mapped as ``escape`` maps it, with or without the
    clearing that ``noise_clear`` adds.
    """
    rng = np.random.default_rng(seed)
    grid = OccupancyGrid(0.1, 0.2, np.array([-3.0, -3.0]), np.array([3.0, 3.0]))
    bearings = np.arange(360) * np.pi / 180.0
    cos, sin = np.cos(bearings), np.sin(bearings)
    for k in range(300):
        position = np.array([0.0, 0.3 * np.sin(k / 30.0)])
        ahead = cos > 1e-6
        ranges = np.full(360, np.inf)
        ranges[ahead] = (FACE - position[0]) / cos[ahead]
        seen = np.isfinite(ranges) & (np.abs(position[1] + ranges * sin) < 2.0) & (ranges < 5.0)
        ranges = ranges + rng.normal(0.0, SIGMA, 360)
        hits = np.where(seen[:, None], position + ranges[:, None] * np.column_stack((cos, sin)),
                        np.nan)
        carved = hits[k % 4::4]
        grid.take_scan(position, carved[np.isfinite(carved[:, 0])], 0.2, hits, None, 0.4,
                       SIGMA if clear else 0.0)
    front = grid.cell(np.array([0.95, 0.0]))[0]
    return int(grid.occupied[front].sum()), int(grid.occupied[front + 1].sum())


@pytest.mark.parametrize("seed", [0, 1])
def test_the_cells_of_short_returns_open_again_and_the_wall_stays(seed):
    kept_front, kept_wall = _noisy_wall(False, seed)
    front, wall = _noisy_wall(True, seed)
    assert kept_front >= 8  # without it the wall grows a cell toward the robot in places
    assert front <= 2
    assert wall == kept_wall >= 40  # the wall's 4 m, every cell of it


def test_a_ray_that_grazes_a_face_past_the_reach_leaves_it():
    grid = OccupancyGrid(0.1, 0.2, np.array([-3.0, -3.0]), np.array([6.0, 3.0]))
    face = np.column_stack((np.arange(0.0, 5.0, 0.05), np.full(100, 1.05)))
    grid.mark(face)  # each face cell at HIT: one drop of HIT opens it
    origin = np.array([-1.0, 1.045])
    before = grid.occupied.copy()
    # Along the face, 0.005 m off it, to hit it 4 m on: it passes every surface point.
    grid_scan.clear_seen_through(grid.arrays, float(origin[0]), float(origin[1]),
                                 np.array([[4.0, 1.05]]), 0.06, 0.015, False, 0.16, HIT)
    near_end = grid.cell(np.array([3.9, 1.05]))
    changed = np.argwhere(before != grid.occupied)
    assert len(changed) and all(abs(i - near_end[0]) <= 2 for i, _ in changed)  # near the end
    assert grid.occupied[grid.cell(np.array([1.0, 1.05]))]


@pytest.mark.parametrize(("sigma", "noise_clear", "clears"),
                         [(0.0, 1, False), (0.02, 1, True), (0.02, 0, False)])
def test_escape_clears_after_the_noise_its_own_scans_show(sigma, noise_clear, clears):
    # The noise is the one the robot measures from its readings (apf_mj.nav.roughness), not a
    # setting of the simulation: exact readings map as they always did.
    rng = np.random.default_rng(3)
    bearings = np.linspace(-2.3, 2.3, 73)
    wall = np.stack([np.full(73, 1.0), np.linspace(-1.0, 1.0, 73)], axis=1)
    controller = EscapeController("escape", ApfParams(), DiffDrive(0.05, 0.31, 20.0, 40.0), 0.2,
                                  escape=EscapeParams(noise_clear=noise_clear))
    for _ in range(40):
        ranges = 1.5 / np.maximum(np.cos(bearings), 0.3) + rng.normal(0.0, sigma, 73)
        controller.update(np.zeros(2), 0.0, np.array([5.0, 0.0]),
                          Percept(wall, ranges, np.zeros(0, dtype=int), wall), 0.02)
    assert (controller._sigma() > 0) == clears
    if clears:
        assert controller._sigma() == pytest.approx(sigma, rel=0.3)
