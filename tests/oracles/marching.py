"""The fast march of :mod:`apf_mj.nav.marching`, with Python's binary heap.

:func:`march` and :func:`unchanged_below` take the arguments of the module's kernels
(:func:`~apf_mj.nav.marching.march`, :func:`~apf_mj.nav.marching._unchanged_below`);
:func:`travel_time` and :class:`Marcher` are the module's own, marching with them.
"""

from __future__ import annotations

import contextlib
import heapq
import math
from collections.abc import Iterator

import numpy as np

from apf_mj.nav import marching
from apf_mj.nav.marching import Reach, Window


def march(speed: np.ndarray, blocked: np.ndarray, si: int, sj: int, dx: float, reach: Reach,
          prior: np.ndarray, below: float) -> np.ndarray:
    """:func:`~apf_mj.nav.marching.march`, by :func:`_march`."""
    window = (reach.i0, reach.i1, reach.j0, reach.j1)
    return _march(speed, blocked, (si, sj), dx, reach.narrow, window, reach.room, reach.keep,
                  prior, below)


def unchanged_below(last_speed: np.ndarray, last_blocked: np.ndarray, last_cost: np.ndarray,
                    speed: np.ndarray, blocked: np.ndarray, si: int, sj: int,
                    went: float) -> float:
    """The cost [m] below which a march's costs stand (the shift ``(si, sj)``), array at a time."""
    old = (slice(si, si + last_cost.shape[0]), slice(sj, sj + last_cost.shape[1]))
    prior = np.full(speed.shape, math.inf)
    prior[old] = last_cost
    changed = np.ones(speed.shape, dtype=bool)  # cells the grid grew by are new
    changed[old] = (last_speed != speed[old]) | (last_blocked != blocked[old])
    below = went
    ii, jj = np.nonzero(changed)
    if len(ii):
        around = np.pad(prior, 1, constant_values=math.inf)
        nearest = np.minimum.reduce([around[ii + 1, jj + 1], around[ii, jj + 1],
                                     around[ii + 2, jj + 1], around[ii + 1, jj],
                                     around[ii + 1, jj + 2]])
        below = min(below, float(nearest.min()))
    return below


@contextlib.contextmanager
def _marching_here() -> Iterator[None]:
    """Within the block, :mod:`apf_mj.nav.marching` marches with this module's forms."""
    kernels = marching.march, marching._unchanged_below
    marching.march, marching._unchanged_below = march, unchanged_below
    try:
        yield
    finally:
        marching.march, marching._unchanged_below = kernels


def travel_time(*args, **options) -> np.ndarray:
    """:func:`~apf_mj.nav.marching.travel_time`, its inputs checked as there."""
    with _marching_here():
        return marching.travel_time(*args, **options)


def cost_below(*args, **options) -> float:
    """:func:`~apf_mj.nav.marching.unchanged_below`, its inputs checked as there."""
    with _marching_here():
        return marching.unchanged_below(*args, **options)


class Marcher(marching.Marcher):
    """:class:`~apf_mj.nav.marching.Marcher`, marching with this module's forms."""

    def march(self, *args, **options) -> np.ndarray:
        """:meth:`~apf_mj.nav.marching.Marcher.march`."""
        with _marching_here():
            return super().march(*args, **options)


def _march(speed: np.ndarray, blocked: np.ndarray, start: tuple[int, int], dx: float,
           narrow: float, window: Window, room: float, keep: float, prior: np.ndarray,
           below: float) -> np.ndarray:
    """:func:`~apf_mj.nav.marching.travel_time` of checked inputs, with a binary heap."""
    ni, nj = speed.shape
    cost = np.full((ni, nj), math.inf)
    known = np.zeros((ni, nj), dtype=bool)
    band: list[tuple[float, int]] = []
    limit = narrow if narrow > 0 else math.inf
    i0, i1, j0, j1 = window
    reached, window_cost = False, math.inf
    if below > 0:
        stands = prior < below
        seen = stands[i0:i1, j0:j1]
        if seen.any():
            reached, window_cost = True, float(prior[i0:i1, j0:j1][seen].min())
            limit = min(limit, window_cost + room)
            # Beyond the window's cost the march drops cells, and so may a march from
            # nothing: only the costs up to there stand.
            stands &= prior <= window_cost
        known[:] = stands
        cost[known] = prior[known]
        for i, j in np.argwhere(~known & ~blocked & _next_to(known)):
            cost[i, j] = _solve(cost, known, speed, int(i), int(j), dx)
            heapq.heappush(band, (float(cost[i, j]), int(i) * nj + int(j)))
    else:
        cost[start] = 0.0
        band.append((0.0, start[0] * nj + start[1]))
    dropped = np.zeros((ni, nj), dtype=bool)
    while band:
        value, k = heapq.heappop(band)
        i, j = divmod(k, nj)
        if known[i, j] or dropped[i, j] or value > cost[i, j]:
            continue  # superseded by a cheaper entry
        if value > limit:
            break
        gap = dx * _window_gap(i, j, window) if reached and value > window_cost else 0.0
        if gap > keep and value + gap > window_cost + room:
            dropped[i, j] = True  # too far off the way to the window: never accepted
            continue
        known[i, j] = True
        if not reached and i0 <= i < i1 and j0 <= j < j1:
            reached, window_cost, limit = True, value, min(limit, value + room)
        for ii, jj in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)):
            if (not (0 <= ii < ni and 0 <= jj < nj) or known[ii, jj] or blocked[ii, jj]
                    or dropped[ii, jj]):
                continue
            v = _solve(cost, known, speed, ii, jj, dx)
            if v < cost[ii, jj]:
                cost[ii, jj] = v
                heapq.heappush(band, (v, ii * nj + jj))
    cost[~known | (cost > limit)] = math.inf
    return cost


def _window_gap(i: int, j: int, window: Window) -> float:
    """The straight line from cell ``(i, j)`` to the nearest cell of ``window`` [cells]."""
    i0, i1, j0, j1 = window
    di = i0 - i if i < i0 else i - i1 + 1 if i >= i1 else 0
    dj = j0 - j if j < j0 else j - j1 + 1 if j >= j1 else 0
    return math.sqrt(di * di + dj * dj)


def _solve(cost: np.ndarray, known: np.ndarray, speed: np.ndarray, i: int, j: int,
           dx: float) -> float:
    """The cost of cell ``(i, j)`` from its accepted neighbours [m] (the module's formula)."""
    ni, nj = cost.shape
    a = min((float(cost[i + d, j]) for d in (-1, 1) if 0 <= i + d < ni and known[i + d, j]),
            default=math.inf)
    b = min((float(cost[i, j + d]) for d in (-1, 1) if 0 <= j + d < nj and known[i, j + d]),
            default=math.inf)
    h = dx / float(speed[i, j])
    if a > b:
        a, b = b, a
    if b - a >= h:
        return a + h
    # Never above the one-sided cost, which rounding could put the root past: a march from
    # nothing met that cost first (from the cheaper neighbour alone) and kept the lesser.
    return min(0.5 * (a + b + math.sqrt(2.0 * h * h - (a - b) * (a - b))), a + h)


def _next_to(cells: np.ndarray) -> np.ndarray:
    """The cells with one of ``cells`` among their four neighbours."""
    out = np.zeros_like(cells)
    out[1:] |= cells[:-1]
    out[:-1] |= cells[1:]
    out[:, 1:] |= cells[:, :-1]
    out[:, :-1] |= cells[:, 1:]
    return out
