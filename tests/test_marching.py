"""The navigation function's fast march: its compiled form, its costs, its narrow band."""

from __future__ import annotations

import numpy as np
import pytest
import skfmm

from apf_mj.nav import compiled
from apf_mj.nav.marching import travel_time


def _grid(rng: np.random.Generator, kind: int) -> tuple[np.ndarray, np.ndarray]:
    shape = (int(rng.integers(1, 45)), int(rng.integers(1, 45)))
    if kind == 0:  # open and even: ties everywhere
        return np.ones(shape), np.zeros(shape, dtype=bool)
    speed = rng.choice([1.0, 0.5, 0.25], shape, p=[0.6, 0.3, 0.1])
    return speed, rng.random(shape) < (0.15 if kind == 1 else 0.45)


@pytest.mark.parametrize("seed", range(30))
def test_the_compiled_march_gives_the_references_costs(seed):
    rng = np.random.default_rng(seed)
    speed, blocked = _grid(rng, seed % 3)
    start = (int(rng.integers(speed.shape[0])), int(rng.integers(speed.shape[1])))
    narrow = float(rng.uniform(0.0, 2.0)) if seed % 2 else 0.0
    assert compiled.enabled()
    fast = travel_time(speed, blocked, start, 0.1, narrow)
    with compiled.numpy_only():
        reference = travel_time(speed, blocked, start, 0.1, narrow)
    np.testing.assert_array_equal(fast, reference)
    assert fast[start] == 0.0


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
