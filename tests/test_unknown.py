"""The learned cost of unknown space: the share of seen cells occupied, and the slower patches."""

import math

import numpy as np
import pytest

from apf_mj.errors import ParameterError
from apf_mj.nav import grid_plan
from apf_mj.nav.mapping import OccupancyGrid
from apf_mj.nav.unknown import HOLD, PATCH, STEP, seen_share, slow_unknown, unknown_cost


def _grid(lower: float = -3.0) -> OccupancyGrid:
    return OccupancyGrid(0.1, 0.2, np.array([lower, lower]), np.array([3.0, 3.0]), 0.4)


def test_the_share_counts_the_seen_cells_that_are_occupied():
    g = _grid()
    assert seen_share(g.arrays) == 0.0 and unknown_cost(g.arrays, 2.0) == 1.0
    g.carve(np.array([-2.05, 0.05]), np.array([[1.95, 0.05]]), 0.0)  # a row of cells carved
    carved = int((g.evidence < 0).sum())
    g.mark(np.array([[2.05, 0.05], [2.05, 0.15], [2.05, 0.25]]))
    assert carved > 30 and seen_share(g.arrays) == pytest.approx(3 / (carved + 3))
    share = 3 / (carved + 3)
    weight = 1.5 / share  # the share's cost 2.5: a level
    assert unknown_cost(g.arrays, weight) == pytest.approx(1.0 + STEP * round(1.5 / STEP))
    assert unknown_cost(g.arrays, 0.0) == 1.0  # no weight: unknown space as the open


@pytest.mark.parametrize("raw, last, level", [
    (2.3, None, 2.5), (2.2, None, 2.0),  # no last level: the nearest
    (2.49, 2.0, 2.0), (2.51, 2.0, 2.5),  # past the midpoint by HOLD, and no sooner
    (1.51, 2.0, 2.0), (1.49, 2.0, 1.5),  # so downwards
    (3.9, 2.0, 4.0),  # far off: the nearest level, not the next
    (2.0, 2.5, 2.5),  # a level already held stays while the share is near it
])
def test_the_cost_keeps_to_its_level_until_the_share_moves_well_past_the_next(raw, last,
                                                                              level):
    g = _grid()
    g.carve(np.array([-2.05, 0.05]), np.array([[1.95, 0.05]]), 0.0)
    g.mark(np.array([[2.05, 0.05]]))
    weight = (raw - 1.0) / seen_share(g.arrays)
    assert STEP == 0.5 and HOLD == 0.25  # the cases above are for these
    assert unknown_cost(g.arrays, weight, last) == pytest.approx(level)


def test_only_the_patches_with_no_cell_seen_are_slowed():
    for lower in (-3.0, -3.2):  # patches are fixed in the plane, whatever the grid's origin
        g = _grid(lower)
        seen = g.cell(np.array([0.05, 0.05]))
        g.evidence[seen] = -1
        speed = np.ones(g.shape)
        slowed = slow_unknown(g.arrays, speed, 2.0)
        slow = speed < 1
        assert slowed == int(slow.sum()) == g.shape[0] * g.shape[1] - PATCH * PATCH
        assert set(np.unique(speed)) == {0.5, 1.0}
        fast = np.argwhere(~slow)
        # The patch of the cell seen: PATCH cells a side, whole cells of the plane.
        corner = np.round((g.origin + fast.min(axis=0) * g.resolution) / g.resolution)
        assert (fast.max(axis=0) - fast.min(axis=0)).tolist() == [PATCH - 1, PATCH - 1]
        assert (corner % PATCH == 0).all() and (fast.min(axis=0) <= seen).all()


def test_a_plan_skirts_unknown_space_where_a_known_way_is_not_much_longer():
    # A known way round the unknown, 8 m against 5 m straight across: at the open's cost the
    # plan cuts across the unknown; at three times it, it takes the known way.
    g = OccupancyGrid(0.1, 0.1, np.array([-4.0, -4.0]), np.array([4.0, 4.0]), 0.2)
    corners = np.array([[-2.45, -0.45], [-2.45, 1.05], [2.55, 1.05], [2.55, -0.45]])
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        g.carve(a, b.reshape(1, 2), 0.0)
    start, goal = corners[0], corners[-1]
    here = g.cell(start)
    open_cost = grid_plan.travel_costs(g, goal)
    dear = grid_plan.travel_costs(g, goal, unknown=3.0)
    assert open_cost[here] == pytest.approx(5.0, abs=0.3)  # straight across
    assert 7.5 < dear[here] < 9.0  # the known way
    straight, round_it = g.way(open_cost, start, 20.0), g.way(dear, start, 20.0)
    assert straight is not None and straight[0][:, 1].max() < 0.0
    assert round_it is not None and round_it[0][:, 1].max() > 1.0
    with pytest.raises(ParameterError):
        grid_plan.travel_costs(g, goal, unknown=0.5)
    with pytest.raises(ParameterError):
        grid_plan.travel_costs(g, goal, unknown=math.inf)
