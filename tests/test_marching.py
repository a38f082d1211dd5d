"""The navigation function's fast march: its costs, its narrow band, its reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
import skfmm
from oracles import marching as oracle

from apf_mj.nav.marching import Marcher, travel_time, unchanged_below


def _grid(rng: np.random.Generator, kind: int) -> tuple[np.ndarray, np.ndarray]:
    shape = (int(rng.integers(1, 45)), int(rng.integers(1, 45)))
    if kind == 0:  # open and even: ties everywhere
        return np.ones(shape), np.zeros(shape, dtype=bool)
    speed = rng.choice([1.0, 0.5, 0.25], shape, p=[0.6, 0.3, 0.1])
    return speed, rng.random(shape) < (0.15 if kind == 1 else 0.45)


@pytest.mark.parametrize("seed", range(30))
def test_the_march_gives_the_references_costs(seed):
    rng = np.random.default_rng(seed)
    speed, blocked = _grid(rng, seed % 3)
    start = (int(rng.integers(speed.shape[0])), int(rng.integers(speed.shape[1])))
    narrow = float(rng.uniform(0.0, 2.0)) if seed % 2 else 0.0
    fast = travel_time(speed, blocked, start, 0.1, narrow)
    reference = oracle.travel_time(speed, blocked, start, 0.1, narrow)
    np.testing.assert_array_equal(fast, reference)
    assert fast[start] == 0.0


@pytest.mark.parametrize("cells", [21, 81, 321])
def test_the_march_on_an_empty_grid_is_the_euclidean_distance(cells):
    # On an open grid of unit speed the cost solves |grad T| = 1 from the start: T = r, the
    # straight line. The same 2 m square, in cells of 10 cm down to 6.25 mm.
    c, h = cells // 2, 2.0 / (cells - 1)
    cost = travel_time(np.ones((cells, cells)), np.zeros((cells, cells), dtype=bool), (c, c), h)
    i, j = np.indices(cost.shape)
    r = h * np.hypot(i - c, j - c)
    # Exact along the axes, where the front comes along one axis only: T = n h.
    np.testing.assert_allclose(cost[c, :], r[c, :], rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(cost[:, c], r[:, c], rtol=1e-12, atol=0.0)
    # Never below r: the distance is convex, so its differences back along each axis are at
    # most h times its gradient, and the update from them is never cheaper than r.
    assert (cost >= r * (1 - 1e-12)).all()
    # Dearest, relatively, next to the start: a diagonal neighbour costs h (1 + 1 / sqrt 2)
    # for r = h sqrt 2, (sqrt 2 - 1) / 2 = 20.7 % too much; farther out the error grows only
    # like h ln(r / h), the first-order march's about a point source (0.29 h next to the
    # start to 1.63 h 128 cells out along the diagonal).
    away = r > 0
    relative = cost[away] / r[away] - 1
    assert relative.max() == pytest.approx((math.sqrt(2) - 1) / 2, rel=1e-12)
    assert relative[r[away] >= 10 * h].max() < 0.07
    assert (cost - r <= h * (0.3 + 0.3 * np.log(np.maximum(r / h, 1.0)))).all()


def test_the_march_converges_to_the_euclidean_distance_as_the_cells_shrink():
    errors = []
    for cells in (21, 81, 321):
        c, h = cells // 2, 2.0 / (cells - 1)
        cost = travel_time(np.ones((cells, cells)), np.zeros((cells, cells), dtype=bool),
                           (c, c), h)
        errors.append(cost[c + round(0.6 / h), c + round(0.8 / h)] - 1.0)
    # 1 m out, at (0.6, 0.8): four times smaller cells, and the error, of order h ln(1 / h),
    # falls to less than half (7.0, 2.7 and 0.9 cm).
    assert 0 < errors[2] < 0.5 * errors[1] < 0.25 * errors[0] < 0.02


def test_costs_in_the_open_and_through_slow_cells():
    cost = travel_time(np.ones((41, 41)), np.zeros((41, 41), dtype=bool), (20, 20), 0.1)
    i, j = np.indices(cost.shape)
    euclid = 0.1 * np.hypot(i - 20, j - 20)
    assert cost[20, 30] == pytest.approx(1.0, abs=1e-12) == cost[10, 20]  # along an axis
    ratio = cost[euclid > 0] / euclid[euclid > 0]
    # First order: exact along the axes, dearer off them (most next to the start).
    assert ratio.min() == pytest.approx(1.0) and ratio.max() < 1.21
    assert cost[20 + 14, 20 + 14] / euclid[34, 34] < 1.05  # and less so far off
    slow = np.ones((3, 11))
    slow[:, 6:] = 0.5
    line = travel_time(slow, np.zeros((3, 11), dtype=bool), (1, 0), 0.1)[1]
    np.testing.assert_allclose(np.diff(line), [0.1] * 5 + [0.2] * 5, atol=1e-12)


def test_walls_are_never_entered_and_what_lies_behind_them_is_not_reached():
    blocked = np.zeros((20, 20), dtype=bool)
    blocked[10, :] = True  # a wall across the grid
    blocked[5, 3:20] = True  # and one with a gap at its end
    cost = travel_time(np.ones((20, 20)), blocked, (2, 10), 0.1)
    assert np.isinf(cost[blocked]).all() and np.isinf(cost[11:]).all()
    assert np.isfinite(cost[6:10]).all()
    # Round the gap, not through the wall: dearer than the straight line across.
    assert cost[6, 10] > 0.1 * 4 + 0.1 * 2 * 7


def test_the_narrow_band_keeps_the_costs_it_reaches():
    rng = np.random.default_rng(7)
    speed, blocked = rng.choice([1.0, 0.5], (50, 60)), rng.random((50, 60)) < 0.1
    blocked[25, 30] = False
    full = travel_time(speed, blocked, (25, 30), 0.1)
    narrow = travel_time(speed, blocked, (25, 30), 0.1, narrow=1.5)
    inside = full <= 1.5
    np.testing.assert_array_equal(narrow[inside], full[inside])
    assert np.isinf(narrow[~inside]).all() and inside.sum() > 100


@pytest.mark.parametrize("seed", range(3))
def test_the_march_agrees_with_scikit_fmms_first_order_one(seed):
    # scikit-fmm starts half a cell from the start cell's centre; within one and a half cells.
    rng = np.random.default_rng(seed)
    speed = rng.choice([1.0, 0.5, 0.25], (60, 80), p=[0.6, 0.3, 0.1])
    blocked = rng.random((60, 80)) < 0.15
    blocked[30, 40] = False
    phi = np.ones((60, 80))
    phi[30, 40] = -1.0
    theirs = np.ma.filled(skfmm.travel_time(np.ma.MaskedArray(phi, blocked), speed, dx=0.1,
                                            order=1), np.inf) + 0.05
    theirs[30, 40] = 0.0
    ours = travel_time(speed, blocked, (30, 40), 0.1)
    assert (np.isfinite(ours) == np.isfinite(theirs)).all()
    reached = np.isfinite(ours)
    assert np.abs(ours[reached] - theirs[reached]).max() <= 0.15 + 1e-9
    far = reached & (theirs > 1.0)
    assert np.median(np.abs(ours[far] - theirs[far]) / theirs[far]) < 0.01


def test_the_inputs_are_checked():
    free = np.zeros((3, 3), dtype=bool)
    with pytest.raises(ValueError, match="outside the grid"):
        travel_time(np.ones((3, 3)), free, (3, 0), 0.1)
    with pytest.raises(ValueError, match="finite and > 0"):
        travel_time(np.zeros((3, 3)), free, (1, 1), 0.1)
    with pytest.raises(ValueError, match="one 2-D grid"):
        travel_time(np.ones((3, 3)), np.zeros((3, 4), dtype=bool), (1, 1), 0.1)
    with pytest.raises(ValueError, match="room"):
        travel_time(np.ones((3, 3)), free, (1, 1), 0.1, near=(0, 1, 0, 1), room=-1.0)
    for keep in (-0.1, math.inf, math.nan):
        with pytest.raises(ValueError, match="keep must be finite and >= 0"):
            travel_time(np.ones((3, 3)), free, (1, 1), 0.1, near=(0, 1, 0, 1), keep=keep)
    with pytest.raises(ValueError, match="one grid"):
        travel_time(np.ones((3, 3)), free, (1, 1), 0.1, prior=np.zeros((2, 2)), below=1.0)
    with pytest.raises(ValueError, match="at the start"):
        travel_time(np.ones((3, 3)), free, (1, 1), 0.1, prior=np.ones((3, 3)), below=1.0)


def _gaps(shape, window):
    """Each cell's straight line to the nearest cell of ``window`` [cells]."""
    i, j = np.indices(shape)
    i0, i1, j0, j1 = window
    di = np.maximum(np.maximum(i0 - i, i - i1 + 1), 0)
    dj = np.maximum(np.maximum(j0 - j, j - j1 + 1), 0)
    return np.hypot(di, dj)


@pytest.mark.parametrize("seed", range(12))
def test_the_march_stops_room_beyond_the_cheapest_cell_of_its_window(seed):
    rng = np.random.default_rng(seed)
    speed, blocked = rng.choice([1.0, 0.5], (60, 60)), rng.random((60, 60)) < 0.1
    blocked[5, 5] = False
    full = travel_time(speed, blocked, (5, 5), 0.1)
    window = (40, 45, 30, 36)
    least = full[40:45, 30:36].min()
    gap = 0.1 * _gaps(full.shape, window)
    for march in (travel_time, oracle.travel_time):
        near = march(speed, blocked, (5, 5), 0.1, near=window, room=1.5)
        # Up to the window's cost, the march from nothing's costs.
        below = full <= least
        np.testing.assert_array_equal(near[below], full[below])
        # Beyond it, only cells whose cost and straight line to the window stay within the
        # room: the way to the window and round it, never cheaper than a whole march...
        kept = np.isfinite(near)
        beyond = kept & (near > least)
        assert (near[beyond] + gap[beyond] <= least + 1.5).all()
        assert (near[kept] >= full[kept]).all()
        # ... and the whole march's costs, but at its rim, where a cell may have been costed
        # without a neighbour that was dropped.
        way = full + gap <= least + 1.5 - 0.5
        assert (way & ~below).sum() > 20
        np.testing.assert_array_equal(near[way], full[way])
        assert kept.sum() < 0.8 * (full <= least + 1.5).sum()  # the costs left out
    # Within ``keep`` of the window every cell is costed up to the room: past the whole grid,
    # the march of every cell up to the room, a whole march's costs.
    for march in (travel_time, oracle.travel_time):
        kept = march(speed, blocked, (5, 5), 0.1, near=window, room=1.5, keep=1e9)
        inside = full <= least + 1.5
        np.testing.assert_array_equal(kept[inside], full[inside])
        assert np.isinf(kept[~inside]).all()
    # A window never reached (walled off) leaves the march to go on as far as it may.
    walled = blocked.copy()
    walled[39:46, 29:37] = True
    np.testing.assert_array_equal(travel_time(speed, walled, (5, 5), 0.1, near=window, room=0.7),
                                  travel_time(speed, walled, (5, 5), 0.1))


def _changed(rng, speed, blocked, start, changes):
    """The grid with ``changes`` random cells' speeds and walls changed (the start kept open)."""
    speed, blocked = speed.copy(), blocked.copy()
    for _ in range(changes):
        i, j = int(rng.integers(speed.shape[0])), int(rng.integers(speed.shape[1]))
        if rng.random() < 0.5:
            speed[i, j] = rng.choice([1.0, 0.5, 0.25])
        else:
            blocked[i, j] = not blocked[i, j]
    blocked[start] = False
    return speed, blocked


@pytest.mark.parametrize("seed", range(60))
def test_a_march_from_the_last_gives_the_costs_of_a_march_from_nothing(seed):
    rng = np.random.default_rng(100 + seed)
    speed, blocked = _grid(rng, seed % 3)
    start = (int(rng.integers(speed.shape[0])), int(rng.integers(speed.shape[1])))
    blocked[start] = False
    narrow = float(rng.uniform(0.5, 3.0)) if seed % 4 == 1 else 0.0
    window = None
    if seed % 4 >= 2:
        i, j = int(rng.integers(speed.shape[0])), int(rng.integers(speed.shape[1]))
        window = (i - 2, i + 3, j - 2, j + 3)
    keep = 0.4 if seed % 8 >= 6 else 0.0  # every cell near the window kept, or the way only
    marcher, slow = Marcher(), oracle.Marcher()
    origin = np.array([1.5, -2.0])
    for step in range(6 if seed % 4 == 3 else 4):
        if step and seed % 4 == 3:  # the window moves (as the robot does), nearer or farther
            di, dj = (int(d) for d in rng.integers(-4, 5, 2))
            window = (window[0] + di, window[1] + di, window[2] + dj, window[3] + dj)
        if step == 2 and seed % 2:  # the grid grows on two sides; its cells keep their places
            grow = ((int(rng.integers(0, 4)), int(rng.integers(0, 4))),
                    (int(rng.integers(0, 4)), int(rng.integers(0, 4))))
            speed = np.pad(speed, grow, constant_values=1.0)
            blocked = np.pad(blocked, grow)
            start = (start[0] + grow[0][0], start[1] + grow[1][0])
            origin = origin - 0.1 * np.array([grow[0][0], grow[1][0]])
            if window is not None:
                window = (window[0] + grow[0][0], window[1] + grow[0][0],
                          window[2] + grow[1][0], window[3] + grow[1][0])
        elif step:
            speed, blocked = _changed(rng, speed, blocked, start, int(rng.integers(0, 6)))
        fresh = travel_time(speed, blocked, start, 0.1, narrow, near=window, room=0.8,
                            keep=keep)
        reference = oracle.travel_time(speed, blocked, start, 0.1, narrow, near=window,
                                       room=0.8, keep=keep)
        again_slowly = slow.march(speed, blocked, start, 0.1, origin, narrow, window, 0.8, keep)
        again = marcher.march(speed, blocked, start, 0.1, origin, narrow, window, 0.8, keep)
        np.testing.assert_array_equal(fresh, reference)
        for found in (again, again_slowly):
            np.testing.assert_array_equal(found, fresh)  # bit for bit


def test_the_cost_below_which_a_march_stands():
    speed, blocked = np.ones((30, 30)), np.zeros((30, 30), dtype=bool)
    cost = travel_time(speed, blocked, (0, 0), 0.1)
    # Nothing changed: everything stands, up to where the last march stopped.
    assert unchanged_below(speed, blocked, cost, speed, blocked, (0, 0)) == np.inf
    assert unchanged_below(speed, blocked, cost, speed, blocked, (0, 0), 1.5) == 1.5
    walled = blocked.copy()
    walled[20, 10] = True
    nearest = min(cost[19, 10], cost[21, 10], cost[20, 9], cost[20, 11], cost[20, 10])
    assert unchanged_below(speed, blocked, cost, speed, walled, (0, 0)) == nearest
    grown = np.pad(speed, ((0, 2), (0, 0)), constant_values=1.0)
    # The cells the grid grew by lie past row 29: the cheapest next to them is on that row.
    assert unchanged_below(speed, blocked, cost, grown, np.pad(blocked, ((0, 2), (0, 0))),
                           (0, 0)) == cost[29].min()
    for case in [(speed, walled, (0, 0)), (grown, np.pad(blocked, ((0, 2), (0, 0))), (0, 0))]:
        reference = oracle.cost_below(speed, blocked, cost, *case)
        assert unchanged_below(speed, blocked, cost, *case) == reference


@pytest.mark.parametrize("seed", range(20))
def test_the_cost_below_agrees_with_the_reference_where_few_cells_changed(seed):
    # Grids of every size, runs of 64 cells cut anywhere, a few changes (or none) of speed or
    # of walls, and some grids grown or moved: the kernel compares a grid that stayed put in
    # runs, the rest cell by cell.
    rng = np.random.default_rng(seed)
    speed, blocked = _grid(rng, 1 + seed % 2)
    blocked[0, 0] = False
    cost = travel_time(speed, blocked, (0, 0), 0.1)
    now_speed, now_blocked = speed.copy(), blocked.copy()
    for _ in range(int(rng.integers(0, 4))):
        i, j = int(rng.integers(0, speed.shape[0])), int(rng.integers(0, speed.shape[1]))
        if rng.random() < 0.5:
            now_speed[i, j] = 1.5 - now_speed[i, j]
        else:
            now_blocked[i, j] = not now_blocked[i, j]
    shift = (0, 0)
    if seed % 4 == 3:  # grown by a row and a column on the low side
        now_speed = np.pad(now_speed, ((1, 0), (1, 0)), constant_values=1.0)
        now_blocked = np.pad(now_blocked, ((1, 0), (1, 0)))
        shift = (1, 1)
    for went in (math.inf, float(np.median(cost[np.isfinite(cost)]))):
        reference = oracle.cost_below(speed, blocked, cost, now_speed, now_blocked, shift, went)
        assert unchanged_below(speed, blocked, cost, now_speed, now_blocked, shift,
                               went) == reference


def test_a_marcher_takes_over_most_costs_when_little_changes():
    speed, blocked = np.ones((80, 80)), np.zeros((80, 80), dtype=bool)
    marcher = Marcher()
    first = marcher.march(speed, blocked, (0, 0), 0.1, np.zeros(2))
    walled = blocked.copy()
    walled[70:72, 70:72] = True  # far from the start: the costs up to there stand
    prior, below = marcher._prior(speed, walled, (0, 0), 0.1, np.zeros(2))
    assert prior.shape == speed.shape and below == first[69, 70]
    assert np.count_nonzero(prior < below) > 0.8 * prior.size
    # A march with a window stands only up to the window's cost: beyond it, it dropped
    # the cells off the way there, and stopped room beyond.
    near = marcher.march(speed, blocked, (0, 0), 0.1, np.zeros(2), near=(10, 11, 10, 11),
                         room=0.5)
    prior, below = marcher._prior(speed, blocked, (0, 0), 0.1, np.zeros(2))
    assert below == first[10, 10] and np.isinf(prior[60, 60])
    assert np.isfinite(near[11, 11]) and np.isinf(near[15, 0])  # a cost of 1.5 m, off the way
    assert first[15, 0] < first[10, 10] + 0.5
    # Another start, or another cell size, marches from nothing.
    for start, dx in (((1, 0), 0.1), ((0, 0), 0.2)):
        prior, below = marcher._prior(speed, walled, start, dx, np.zeros(2))
        assert prior.size == 0 and below == 0.0


@pytest.mark.parametrize("dx", [0.1, 1000.1])
def test_a_march_from_the_last_is_bit_for_bit_where_rounding_could_part_them(dx):
    # The map's own speeds and a few walls flipped each time: the root of two neighbours'
    # costs can round a last bit above the one-sided cost, which a march from nothing kept.
    for seed in range(150):
        rng = np.random.default_rng(seed + (302 if seed == 0 else 0))
        speed = rng.choice([1.0, 0.5, 0.25], (60, 60), p=[0.6, 0.25, 0.15])
        blocked = rng.random((60, 60)) < 0.1
        start = (int(rng.integers(60)), int(rng.integers(60)))
        blocked[start] = False
        marcher = Marcher()
        marcher.march(speed, blocked, start, dx, np.zeros(2))
        for _ in range(5):
            blocked = blocked.copy()
            for _ in range(3):
                i, j = int(rng.integers(60)), int(rng.integers(60))
                if (i, j) != start:
                    blocked[i, j] = not blocked[i, j]
            again = marcher.march(speed, blocked, start, dx, np.zeros(2))
            np.testing.assert_array_equal(again, travel_time(speed, blocked, start, dx))


def test_bad_inputs_to_a_march_are_refused_clearly():
    speed, free = np.ones((4, 4)), np.zeros((4, 4), dtype=bool)
    np.testing.assert_array_equal(travel_time(speed, free, np.array([1, 2]), 0.1),
                                  travel_time(speed, free, (1, 2), 0.1))
    # The reference, too, takes NumPy's integers as a start.
    np.testing.assert_array_equal(oracle.travel_time(speed, free, np.array([1, 2]), 0.1),
                                  oracle.travel_time(speed, free, (1, 2), 0.1))
    for case, match in [({"start": (1.5, 2)}, "start must be 2 integers"),
                        ({"near": (0.0, 1.0, 0.0, 1.0)}, "near must be 4 integers"),
                        ({"near": (0, 1, 0)}, "near must be 4 integers"),
                        ({"dx": np.inf}, "finite and > 0"),
                        ({"narrow": np.nan}, "NaN"),
                        ({"near": (0, 1, 0, 1), "room": np.inf}, "room must be finite"),
                        ({"prior": np.full((4, 4), -1.0), "below": 1.0}, "negative or NaN"),
                        ({"prior": np.full((4, 4), np.nan), "below": 1.0}, "negative or NaN")]:
        args = {"start": (1, 2), "dx": 0.1, **case}
        start, dx = args.pop("start"), args.pop("dx")
        with pytest.raises(ValueError, match=match):
            travel_time(speed, free, start, dx, **args)
    cost = travel_time(speed, free, (0, 0), 0.1)
    with pytest.raises(ValueError, match="does not lie within"):
        unchanged_below(speed, free, cost, speed[:3], free[:3], (0, 0))
    with pytest.raises(ValueError, match="does not lie within"):
        unchanged_below(speed, free, cost, speed, free, (-1, 0))
    with pytest.raises(ValueError, match="one 2-D shape"):
        unchanged_below(speed, free, cost, speed, free[:3], (0, 0))
    marcher = Marcher()
    with pytest.raises(ValueError, match="origin must be two finite numbers"):
        marcher.march(speed, free, (0, 0), 0.1, np.zeros(3))
    with pytest.raises(ValueError, match="one 2-D grid"):  # checked before the last march is read
        marcher.march(speed, free[:3], (0, 0), 0.1, np.zeros(2))
