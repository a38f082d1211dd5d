"""The fast march of escape's navigation function: travel costs over a grid, from one cell.

The cost ``T`` of a cell solves the eikonal equation ``|grad T| = 1 / F`` (``F`` the cell's
relative speed, 1 in the open): Sethian's fast marching method, first order on the four
neighbours. A cell's cost, from the cheapest accepted neighbour along each axis ``a <= b``
and ``h = dx / F``, is ``a + h`` where ``b - a >= h`` (the front comes along one axis) and
else the root of ``(T - a)^2 + (T - b)^2 = h^2``: ``(a + b + sqrt(2 h^2 - (a - b)^2)) / 2``.
Cells are accepted cheapest first (ties by their index in the flattened grid), each updating
its four neighbours; a blocked cell is never entered. The march stops at the first cell
dearer than ``narrow`` when that is > 0: the cells it did not reach cost inf.

:func:`travel_time` is the readable form, in Python; :func:`apf_mj.nav.compiled.travel_time`
gives the same costs, bit for bit, three times faster than scikit-fmm's second-order march on
the same grid. (It may accept cells as cheap as each other in another order, which changes no
cost: a cell is dearer than each neighbour its cost comes from, for speeds at which ``h^2``
does not underflow.)
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from apf_mj.nav import compiled


def travel_time(speed: np.ndarray, blocked: np.ndarray, start: tuple[int, int], dx: float,
                narrow: float = 0.0) -> np.ndarray:
    """Travel cost [m] from cell ``start`` to every cell; inf where blocked or not reached.

    Args:
        speed: Relative speed of every cell (ni, nj), finite and > 0 [-].
        blocked: Cells never entered (ni, nj); ``start`` itself is not checked.
        start: The cell (i, j) of cost 0.
        dx: Cell size [m].
        narrow: If > 0, the march stops beyond this cost [m].

    Raises:
        ValueError: The grids differ in shape, ``start`` lies outside them, or a speed or
            ``dx`` is not finite and > 0.
    """
    speed = np.ascontiguousarray(speed, dtype=float)
    blocked = np.ascontiguousarray(blocked, dtype=np.bool_)
    if speed.ndim != 2 or blocked.shape != speed.shape:
        raise ValueError(f"speed {speed.shape} and blocked {blocked.shape}: one 2-D grid")
    if not (0 <= start[0] < speed.shape[0] and 0 <= start[1] < speed.shape[1]):
        raise ValueError(f"start {tuple(start)} lies outside the grid {speed.shape}")
    if not (dx > 0 and np.all(speed > 0) and np.all(np.isfinite(speed))):
        raise ValueError("the cell size and every speed must be finite and > 0")
    if compiled.enabled():
        return compiled.travel_time(speed, blocked, int(start[0]), int(start[1]), float(dx),
                                    float(narrow))
    ni, nj = speed.shape
    cost = np.full((ni, nj), math.inf)
    known = np.zeros((ni, nj), dtype=bool)
    cost[start] = 0.0
    band = [(0.0, start[0] * nj + start[1])]
    while band:
        value, k = heapq.heappop(band)
        i, j = divmod(k, nj)
        if known[i, j] or value > cost[i, j]:
            continue  # superseded by a cheaper entry
        if narrow > 0 and value > narrow:
            break
        known[i, j] = True
        for ii, jj in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)):
            if not (0 <= ii < ni and 0 <= jj < nj) or known[ii, jj] or blocked[ii, jj]:
                continue
            a = min((float(cost[ii + d, jj]) for d in (-1, 1)
                     if 0 <= ii + d < ni and known[ii + d, jj]), default=math.inf)
            b = min((float(cost[ii, jj + d]) for d in (-1, 1)
                     if 0 <= jj + d < nj and known[ii, jj + d]), default=math.inf)
            h = dx / float(speed[ii, jj])
            if a > b:
                a, b = b, a
            if b - a >= h:
                v = a + h
            else:
                v = 0.5 * (a + b + math.sqrt(2.0 * h * h - (a - b) * (a - b)))
            if v < cost[ii, jj]:
                cost[ii, jj] = v
                heapq.heappush(band, (v, ii * nj + jj))
    cost[~known] = math.inf
    return cost
