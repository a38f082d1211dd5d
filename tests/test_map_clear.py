"""What ``map_clear`` forgets: cells a ray saw through, not a wall's face it ran along."""

import numpy as np
import pytest

from apf_mj.nav.mapping import OccupancyGrid


def _grid():
    grid = OccupancyGrid(0.1, 0.2, np.array([-3.0, -3.0]), np.array([6.0, 3.0]), 0.5)
    face = np.column_stack((np.arange(0.0, 5.0, 0.05), np.full(100, 1.05)))  # a wall's face
    person = np.array([[2.05 + 0.1 * i, -0.95 + 0.1 * j] for i in range(2) for j in range(2)])
    back = np.column_stack((np.arange(0.0, 5.0, 0.05), np.full(100, -2.05)))  # a wall behind
    for points in (face, face, person, person, back, back):
        grid.mark(points)
    return grid, person


@pytest.mark.parametrize("come_out", [False, True])
def test_a_ray_through_a_person_clears_it_and_one_along_a_face_only_without_come_out(come_out):
    grid, person = _grid()
    origin = np.array([-1.0, 1.04])
    along = np.array([[4.5, 1.05]])  # runs inside the face's cells, ends on the face
    (i0, j), (i1, _) = grid.cell(np.array([0.0, 1.05])), grid.cell(np.array([4.0, 1.05]))
    face_before = int(grid.occupied[i0:i1, j].sum())
    grid.clear_seen(origin, along, 0.3, 0.03, come_out)
    face_after = int(grid.occupied[i0:i1, j].sum())
    assert face_before >= 39
    assert (face_after == face_before) == come_out
    # A ray through the person's cell, out into free space, to the wall behind.
    centre = person[0]
    end = origin + (centre - origin) * (-2.05 - origin[1]) / (centre[1] - origin[1])
    assert grid.occupied[grid.cell(centre)]
    grid.clear_seen(origin, end.reshape(1, 2), 0.3, 0.03, come_out)
    assert not grid.occupied[grid.cell(centre)]
    assert grid.occupied[grid.cell(end)]
