"""Compiled forms of the per-update kernels, with numba.

The NumPy functions of :mod:`~apf_mj.nav.perception`, :mod:`~apf_mj.nav.fields`,
:mod:`~apf_mj.nav.drive` and :mod:`~apf_mj.nav.controller` are the readable reference; each
dispatches its common case to the loop here that computes the same thing in one call, without
the NumPy calls' overhead per small array. :func:`safe_twists` and :func:`safe_wheels` are the
safety layer's (:mod:`~apf_mj.nav.safety`), through :func:`safe_twists_of` and
:func:`safe_wheels_of`. ``tests/test_compiled.py`` ties every kernel to its reference.

The same formulas, in the same order, give the same numbers, with one exception: NumPy may
evaluate ``arctan2`` and ``**`` with SIMD routines (SVML, on CPUs with AVX-512) that differ
from the C library's in the last bit; these loops use the C library's. Elsewhere (``+ - * /``,
``sqrt``, ``hypot``, ``sin``, ``cos``, ``%``) the results are bit for bit NumPy's. Sums over a
run's points run in the points' order, as ``np.bincount`` does.

``error_model="numpy"``: a division by zero gives ``inf`` or NaN, as in NumPy, not an exception.
``cache=True`` keeps the machine code next to this file (or in numba's per-user cache when
that is read-only), so a run pays for loading it once per process, never for compiling. Set
``APF_MJ_COMPILED=0`` in the environment, or use :func:`numpy_only`, to run the NumPy forms.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from apf_mj.nav.controller import KnownPoints, steer
from apf_mj.nav.jit import kernel
from apf_mj.nav.perception import grow_points

_enabled = True
_kernel = kernel


def enabled() -> bool:
    """Whether the NumPy functions dispatch to the compiled kernels."""
    return _enabled


@contextmanager
def numpy_only() -> Iterator[None]:
    """Within the block, every function runs its NumPy form (for tests and comparisons)."""
    global _enabled
    before, _enabled = _enabled, False
    try:
        yield
    finally:
        _enabled = before


# --- perception -------------------------------------------------------------------------


# --- the occupancy grid's walks (mapping, escape) -------------------------------------------

_STEPS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])


@_kernel
def _in_sight(occupied: np.ndarray, i0: int, j0: int, i1: int, j1: int) -> bool:
    """``OccupancyGrid._in_sight``: no occupied cell between the two cells' centres."""
    ni, nj = occupied.shape
    di, dj = i1 - i0, j1 - j0
    count = int(math.ceil(2 * max(abs(di), abs(dj))))
    for s in range(1, count + 1):
        t = s / count
        a = int(math.floor(i0 + 0.5 + t * di))
        b = int(math.floor(j0 + 0.5 + t * dj))
        if 0 <= a < ni and 0 <= b < nj and occupied[a, b]:
            return False
    return True


@_kernel
def _nearest_reachable(values: np.ndarray, occupied: np.ndarray, i: int, j: int,
                       resolution: float) -> tuple[int, int]:
    """:meth:`~apf_mj.nav.mapping.OccupancyGrid._nearest_reachable`; ``(-1, -1)`` for None."""
    ni, nj = values.shape
    for radius in range(0, max(ni, nj)):
        lo_i, hi_i = max(i - radius, 0), min(i + radius + 1, ni)
        lo_j, hi_j = max(j - radius, 0), min(j + radius + 1, nj)
        if lo_i >= hi_i or lo_j >= hi_j:
            continue
        cells = (hi_i - lo_i) * (hi_j - lo_j)
        flats = np.empty(cells, dtype=np.int64)
        rings = np.empty(cells, dtype=np.int64)
        n = 0
        for a in range(lo_i, hi_i):  # row-major, as the window is raveled
            for b in range(lo_j, hi_j):
                if math.isfinite(values[a, b]):
                    flats[n] = (a - lo_i) * (hi_j - lo_j) + (b - lo_j)
                    rings[n] = (a - i) * (a - i) + (b - j) * (b - j)
                    n += 1
        if n:
            order = np.argsort(rings[:n], kind="mergesort")  # stable, as NumPy's
            for k in order:
                a = lo_i + flats[k] // (hi_j - lo_j)
                b = lo_j + flats[k] % (hi_j - lo_j)
                if (a == i and b == j) or _in_sight(occupied, i, j, a, b):
                    return a, b
        if radius * resolution > 2.0:
            return -1, -1
    return -1, -1


@_kernel
def _downhill(values: np.ndarray, i: int, j: int) -> tuple[int, int]:
    """The cheapest neighbour of cell ``(i, j)`` inside the grid, the first of equals."""
    ni, nj = values.shape
    bi, bj = -1, -1
    for k in range(8):
        a, b = i + _STEPS[k, 0], j + _STEPS[k, 1]
        if 0 <= a < ni and 0 <= b < nj and (bi < 0 or values[a, b] < values[bi, bj]):
            bi, bj = a, b
    return bi, bj


@_kernel
def way(values: np.ndarray, occupied: np.ndarray, x: float, y: float, origin_x: float,
        origin_y: float, resolution: float, length: float) -> tuple[np.ndarray, float]:
    """:meth:`~apf_mj.nav.mapping.OccupancyGrid.way` on the filled navigation function.

    Returns:
        The cells passed (K, 2), none when nothing near the start is reachable, and the
        remaining distance from the first.
    """
    ci = int(math.floor((x - origin_x) / resolution))
    cj = int(math.floor((y - origin_y) / resolution))
    i, j = _nearest_reachable(values, occupied, ci, cj, resolution)
    if i < 0:
        return np.empty((0, 2), dtype=np.int64), math.inf
    remaining = values[i, j]
    dx = origin_x + (i + 0.5) * resolution - x
    dy = origin_y + (j + 0.5) * resolution - y
    travelled = math.sqrt(dx * dx + dy * dy)
    most = int(math.ceil(max(length - travelled, 0.0) / resolution)) + 2
    cells = np.empty((most, 2), dtype=np.int64)
    cells[0, 0], cells[0, 1] = i, j
    count = 1
    while travelled < length and values[i, j] > 0 and count < most:
        a, b = _downhill(values, i, j)
        if values[a, b] >= values[i, j]:
            break
        travelled += resolution * math.hypot(a - i, b - j)
        i, j = a, b
        cells[count, 0], cells[count, 1] = i, j
        count += 1
    return cells[:count], remaining


@_kernel
def _move_entry(values: np.ndarray, cells: np.ndarray, where: np.ndarray, source: int,
                target: int) -> None:
    """Move :func:`travel_time`'s heap entry ``source`` into the hole at ``target``."""
    values[target], cells[target] = values[source], cells[source]
    where[cells[target]] = target


_DROPPED = -2
""":func:`travel_time`'s mark (in ``where``) of a cell it will never accept."""
_ARITY = 4
""":func:`travel_time`'s heap: children of each node (the code picks among exactly four)."""


@_kernel
def _window_gap(i: int, j: int, wi0: int, wi1: int, wj0: int, wj1: int) -> float:
    """Cells from ``(i, j)`` to the nearest of the window ``[wi0, wi1) x [wj0, wj1)``."""
    di = wi0 - i if i < wi0 else i - wi1 + 1 if i >= wi1 else 0
    dj = wj0 - j if j < wj0 else j - wj1 + 1 if j >= wj1 else 0
    return math.sqrt(di * di + dj * dj)


@_kernel
def travel_time(speed: np.ndarray, blocked: np.ndarray, si: int, sj: int, dx: float,
                narrow: float, wi0: int, wi1: int, wj0: int, wj1: int, room: float,
                keep: float, prior: np.ndarray, below: float) -> np.ndarray:
    """:func:`apf_mj.nav.marching.travel_time`: the band a 4-ary heap whose entries move.

    The window ``near`` is ``[wi0, wi1) x [wj0, wj1)`` (clipped; empty for none), and
    ``prior`` an empty array when there is none. Each cell has at most one entry, lowered in
    place when the cell's cost falls, where the reference pushes another. Cells as cheap as
    each other may be accepted in another order than the reference's: a cell's cost comes
    from cheaper cells only (it is dearer than each neighbour it is computed from), so the
    costs are the same. A cell left out beyond the window's cost is marked in ``where``
    (:data:`_DROPPED`) and never costed again. A node has four children: an entry sinks
    through half as many levels as in a binary heap, for about as many comparisons.
    """
    ni, nj = speed.shape
    flat_speed, flat_blocked = speed.ravel(), blocked.ravel()
    cost = np.empty(ni * nj)
    known = np.zeros(ni * nj, dtype=np.bool_)
    where = np.full(ni * nj, -1, dtype=np.int32)  # a cell's entry in the band, -1 if none
    values = np.empty(ni * nj + _ARITY)
    cells = np.empty(ni * nj, dtype=np.int32)
    n = 0
    limit = narrow if narrow > 0 else np.inf
    reached, window_cost = False, np.inf
    # Cells taken over from ``prior`` that border others: their neighbours are costed first,
    # as if each had just been accepted, and the march goes on from the band they make.
    taken = np.empty(ni * nj if below > 0 else 0, dtype=np.int32)
    count = 0
    if below > 0:
        least = np.inf
        for i in range(wi0, wi1):
            for j in range(wj0, wj1):
                if prior[i, j] < below and prior[i, j] < least:
                    least = prior[i, j]
        if least < np.inf:
            reached, window_cost, limit = True, least, min(limit, least + room)
        flat_prior = prior.ravel()
        # The costs that stand, as far as this march goes; beyond the window's cost it drops
        # cells, and so may a march from nothing: only the costs up to there.
        top = min(limit, window_cost)
        for k in range(ni * nj):
            stands = flat_prior[k] < below and flat_prior[k] <= top
            cost[k], known[k] = flat_prior[k] if stands else np.inf, stands
        for i in range(ni):  # without branches on the neighbours: walls make them erratic
            for j in range(nj):
                k = i * nj + j
                if known[k]:
                    taken[count] = k
                    count += (((i > 0) & ~known[k - nj if i > 0 else k])
                              | ((i < ni - 1) & ~known[k + nj if i < ni - 1 else k])
                              | ((j > 0) & ~known[k - 1 if j > 0 else k])
                              | ((j < nj - 1) & ~known[k + 1 if j < nj - 1 else k]))
    else:
        cost[:] = np.inf
        start = si * nj + sj
        cost[start] = 0.0
        values[0], cells[0], where[start], n = 0.0, start, 0, 1
    t = 0
    while t < count or n:
        if t < count:
            k, t = taken[t], t + 1
            i, j = k // nj, k % nj
        else:
            k, value = cells[0], values[0]
            where[k] = -1
            n -= 1
            if n:  # the last entry into the hole at the top, sunk past cheaper children
                last_value, last_cell = values[n], cells[n]
                p = 0
                for c in range(n, n + _ARITY - 1):  # past the last entry: children never taken
                    values[c] = np.inf
                while True:
                    c = _ARITY * p + 1
                    if c >= n:
                        break
                    c0 = c + (values[c + 1] < values[c])  # the cheapest of the four, the
                    c1 = c + 2 + (values[c + 3] < values[c + 2])  # first of equals
                    c = c1 if values[c1] < values[c0] else c0
                    if not values[c] < last_value:
                        break
                    _move_entry(values, cells, where, c, p)
                    p = c
                values[p], cells[p] = last_value, last_cell
                where[last_cell] = p
            if value > limit:
                break
            i, j = k // nj, k % nj
            if reached and value > window_cost:
                gap = dx * _window_gap(i, j, wi0, wi1, wj0, wj1)
                dropped = gap > keep and value + gap > window_cost + room
            else:
                dropped = False
            if dropped:
                where[k] = _DROPPED  # too far off the way to the window: never accepted
                continue
            known[k] = True
            if not reached and wi0 <= i < wi1 and wj0 <= j < wj1:
                reached, window_cost, limit = True, value, min(limit, value + room)
        for side in range(4):
            mi, mj = (i - 1, j) if side == 0 else (i + 1, j) if side == 1 else (
                (i, j - 1) if side == 2 else (i, j + 1))
            if mi < 0 or mi >= ni or mj < 0 or mj >= nj:
                continue
            m = mi * nj + mj
            if known[m] or flat_blocked[m] or where[m] == _DROPPED:
                continue
            a = b = np.inf
            if mi > 0 and known[m - nj]:
                a = cost[m - nj]
            if mi < ni - 1 and known[m + nj] and cost[m + nj] < a:
                a = cost[m + nj]
            if mj > 0 and known[m - 1]:
                b = cost[m - 1]
            if mj < nj - 1 and known[m + 1] and cost[m + 1] < b:
                b = cost[m + 1]
            h = dx / flat_speed[m]
            if a > b:
                a, b = b, a
            if b - a >= h:
                v = a + h
            else:  # never above the one-sided cost (marching._solve says why)
                v = min(0.5 * (a + b + math.sqrt(2.0 * h * h - (a - b) * (a - b))), a + h)
            if v < cost[m] and not v > limit:  # one past the limit is never accepted
                cost[m] = v
                p = where[m]
                if p < 0:
                    p, n = n, n + 1
                while p:  # the hole up past dearer parents, then the entry into it
                    q = (p - 1) // _ARITY
                    if not v < values[q]:
                        break
                    _move_entry(values, cells, where, q, p)
                    p = q
                values[p], cells[p] = v, m
                where[m] = p
    for k in range(ni * nj):  # the cells never accepted (in the band, dropped): no cost
        if not known[k]:
            cost[k] = np.inf
    return cost.reshape(ni, nj)


@_kernel
def _cheaper_around(last_cost: np.ndarray, a: int, b: int, below: float) -> float:
    """The least of ``below`` and the last costs of cell ``(a, b)`` and its four neighbours."""
    oi, oj = last_cost.shape
    for side in range(5):
        c, d = (a, b) if side == 0 else (a - 1, b) if side == 1 else (
            (a + 1, b) if side == 2 else (a, b - 1) if side == 3 else (a, b + 1))
        if 0 <= c < oi and 0 <= d < oj and last_cost[c, d] < below:
            below = last_cost[c, d]
    return below


_RUN = 64
""":func:`unchanged_below` compares cells in runs of this many, each at once, before one by one."""


@_kernel
def unchanged_below(last_speed: np.ndarray, last_blocked: np.ndarray, last_cost: np.ndarray,
                    speed: np.ndarray, blocked: np.ndarray, si: int, sj: int,
                    went: float) -> float:
    """:func:`apf_mj.nav.marching.unchanged_below`, the shift ``(si, sj)``.

    A grid that neither grew nor moved (the common case) is compared in runs of
    :data:`_RUN` cells, without a branch a cell: the changes are few, and only the runs with
    one are looked at cell by cell.
    """
    ni, nj = speed.shape
    oi, oj = last_cost.shape
    below = went
    if si == 0 and sj == 0 and (oi, oj) == (ni, nj):
        was_speed, was_blocked = last_speed.ravel(), last_blocked.ravel()
        now_speed, now_blocked = speed.ravel(), blocked.ravel()
        for start in range(0, ni * nj, _RUN):
            end = min(start + _RUN, ni * nj)
            same = True
            for k in range(start, end):
                same &= (was_speed[k] == now_speed[k]) & (was_blocked[k] == now_blocked[k])
            if same:
                continue
            for k in range(start, end):
                if was_speed[k] != now_speed[k] or was_blocked[k] != now_blocked[k]:
                    below = _cheaper_around(last_cost, k // nj, k % nj, below)
        return below
    for i in range(ni):
        for j in range(nj):
            a, b = i - si, j - sj
            if (0 <= a < oi and 0 <= b < oj and last_speed[a, b] == speed[i, j]
                    and last_blocked[a, b] == blocked[i, j]):
                continue
            below = _cheaper_around(last_cost, a, b, below)
    return below


@_kernel
def way_blocked(values: np.ndarray, counts: np.ndarray, i: int, j: int, resolution: float,
                check_ahead: float) -> bool:
    """:meth:`~apf_mj.nav.escape.EscapeController._way_blocked` from cell ``(i, j)``.

    ``counts`` are the grid's counts of occupied cells within the inflation (> 0: blocked).
    """
    ni, nj = values.shape
    if not (0 <= i < ni and 0 <= j < nj):
        return True
    start_blocked = counts[i, j] > 0
    travelled = 0.0
    while travelled < check_ahead and values[i, j] > 0:
        a, b = _downhill(values, i, j)
        if values[a, b] >= values[i, j]:
            return not math.isfinite(values[i, j])
        i, j = a, b
        travelled += resolution
        if counts[i, j] > 0 and not start_blocked:
            return True
    return False


@_kernel
def clear_line(counts: np.ndarray, x: float, y: float, ends: np.ndarray, origin_x: float,
               origin_y: float, resolution: float, skip: float) -> np.ndarray:
    """:meth:`~apf_mj.nav.mapping.OccupancyGrid.clear_line` on one band's counts."""
    ni, nj = counts.shape
    k = ends.shape[0]
    lengths = np.empty(k)
    longest = 0.0
    for e in range(k):
        lengths[e] = math.hypot(ends[e, 0] - x, ends[e, 1] - y)
        longest = max(longest, lengths[e])
    step = 0.5 * resolution
    samples = int(math.ceil(longest / step)) + 1
    clear = np.ones(k, dtype=np.bool_)
    for e in range(k):
        ox, oy = ends[e, 0] - x, ends[e, 1] - y
        ux = ox / lengths[e] if lengths[e] > 0 else 0.0
        uy = oy / lengths[e] if lengths[e] > 0 else 0.0
        for s in range(samples):
            along = s * step
            if along > lengths[e]:
                break
            if along < skip:
                continue
            a = int(math.floor((x + ux * along - origin_x) / resolution))
            b = int(math.floor((y + uy * along - origin_y) / resolution))
            if 0 <= a < ni and 0 <= b < nj and counts[a, b] > 0:
                clear[e] = False
                break
    return clear


@_kernel
def _cell_of(x: float, y: float, origin_x: float, origin_y: float, resolution: float
             ) -> tuple[int, int]:
    return (int(math.floor((x - origin_x) / resolution)),
            int(math.floor((y - origin_y) / resolution)))


@_kernel
def _grow_disc(count: np.ndarray, disc: np.ndarray, i: int, j: int, sign: int) -> None:
    ni, nj = count.shape
    for m in range(disc.shape[0]):
        a, b = i + disc[m, 0], j + disc[m, 1]
        if 0 <= a < ni and 0 <= b < nj:
            count[a, b] += sign


@_kernel
def speeds(inner: np.ndarray, outer: np.ndarray) -> np.ndarray:
    """:meth:`~apf_mj.nav.mapping.OccupancyGrid.speed` from its comfort bands' counts."""
    ni, nj = inner.shape
    speed = np.empty((ni, nj))
    for i in range(ni):
        for j in range(nj):
            speed[i, j] = 0.25 if inner[i, j] > 0 else 0.5 if outer[i, j] > 0 else 1.0
    return speed


@_kernel
def planning_mask(inflated: np.ndarray, occupied: np.ndarray, gi: int, gj: int,
                  disc: np.ndarray) -> np.ndarray:
    """:meth:`~apf_mj.nav.mapping.OccupancyGrid._planning_mask` for the goal in ``(gi, gj)``.

    Blocked where ``inflated`` > 0, but occupied only within ``disc`` (offsets (K, 2)) of the
    goal, and open at the goal: one pass, where the NumPy form makes a dozen small calls.
    """
    ni, nj = inflated.shape
    mask = np.empty((ni, nj), dtype=np.bool_)
    flat_mask, flat_inflated = mask.ravel(), inflated.ravel()
    for k in range(ni * nj):
        flat_mask[k] = flat_inflated[k] > 0
    for k in range(disc.shape[0]):
        a, b = gi + disc[k, 0], gj + disc[k, 1]
        if 0 <= a < ni and 0 <= b < nj:
            mask[a, b] = occupied[a, b]
    if 0 <= gi < ni and 0 <= gj < nj:
        mask[gi, gj] = False
    return mask


@_kernel
def add_discs(count: np.ndarray, disc: np.ndarray, cells: np.ndarray, signs: np.ndarray
              ) -> None:
    """Add ``signs[k]`` around each of ``cells`` (K, 2) over the disc of offsets ``disc``.

    The counts of :meth:`~apf_mj.nav.mapping.OccupancyGrid._settle`, in place, inside the grid.
    """
    for k in range(cells.shape[0]):
        _grow_disc(count, disc, cells[k, 0], cells[k, 1], signs[k])


@_kernel
def ray_cells(x: float, y: float, ends: np.ndarray, short: float, step: float,
              origin_x: float, origin_y: float, resolution: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """The cells of the samples that :meth:`~apf_mj.nav.mapping.OccupancyGrid.carve` takes.

    Along rays from ``(x, y)`` to ``ends`` (K, 2), each longer than ``short``, ray by ray.

    Returns:
        The cells (N, 2) and the samples' lower and upper corner ``(x0, y0, x1, y1)`` [m].
    """
    k = ends.shape[0]
    lengths = np.empty(k)
    longest = -math.inf
    for e in range(k):
        lengths[e] = math.hypot(ends[e, 0] - x, ends[e, 1] - y)
        longest = max(longest, lengths[e])
    count = int(math.ceil((longest - short) / step)) + 1
    cells = np.empty((k * count, 2), dtype=np.int64)
    box = np.array([math.inf, math.inf, -math.inf, -math.inf])
    n = 0
    for e in range(k):
        ux, uy = (ends[e, 0] - x) / lengths[e], (ends[e, 1] - y) / lengths[e]
        for s in range(count):
            along = s * step
            if not along <= lengths[e] - short:
                break
            px, py = x + ux * along, y + uy * along
            box[0], box[1] = min(box[0], px), min(box[1], py)
            box[2], box[3] = max(box[2], px), max(box[3], py)
            cells[n, 0], cells[n, 1] = _cell_of(px, py, origin_x, origin_y, resolution)
            n += 1
    return cells[:n], box


@_kernel
def _finite_rows(hits: np.ndarray) -> np.ndarray:
    """The rows of ``hits`` (N, 2) whose x is finite, in order: the rays that hit something."""
    count = 0
    for i in range(len(hits)):
        if math.isfinite(hits[i, 0]):
            count += 1
    finite = np.empty((count, 2))
    count = 0
    for i in range(len(hits)):
        if math.isfinite(hits[i, 0]):
            finite[count, 0], finite[count, 1] = hits[i, 0], hits[i, 1]
            count += 1
    return finite


# --- escape's map: one scan into the grid ---------------------------------------------------


@_kernel
def _near_edge(cells: np.ndarray, n: int, ni: int, nj: int, room: int) -> bool:
    """``OccupancyGrid._too_near_the_edge`` of the first ``n`` of ``cells``."""
    for k in range(n):
        a, b = cells[k, 0], cells[k, 1]
        if a < room or b < room or a >= ni - room or b >= nj - room:
            return True
    return False


@_kernel
def _settle(evidence: np.ndarray, occupied: np.ndarray, c0: np.ndarray, c1: np.ndarray,
            c2: np.ndarray, bands: int, d0: np.ndarray, d1: np.ndarray, d2: np.ndarray,
            flat: np.ndarray) -> bool:
    """``OccupancyGrid._settle`` of the distinct flat cells ``flat``; whether any changed."""
    nj = evidence.shape[1]
    changed = False
    for f in flat:
        i, j = f // nj, f % nj
        now = evidence[i, j] > 0
        if now == occupied[i, j]:
            continue
        changed = True
        occupied[i, j] = now
        sign = 1 if now else -1
        _grow_disc(c0, d0, i, j, sign)
        if bands > 1:
            _grow_disc(c1, d1, i, j, sign)
            _grow_disc(c2, d2, i, j, sign)
    return changed


@_kernel
def _distinct(cells: np.ndarray, n: int, nj: int, stamp: np.ndarray) -> np.ndarray:
    """The distinct flat cells of the first ``n`` of ``cells`` (K, 2), in order of first sight.

    ``stamp`` (int32, one entry per cell, then a counter) marks the cells seen: each call
    counts on the counter, so nothing need be cleared, and starts afresh when it would run over.
    """
    last = stamp.shape[0] - 1
    if stamp[last] >= 2**31 - 2:
        stamp[:] = 0
    stamp[last] += 1
    mark = stamp[last]
    flat = np.empty(n, dtype=np.int64)
    k = 0
    for e in range(n):
        f = cells[e, 0] * nj + cells[e, 1]
        if stamp[f] != mark:
            stamp[f] = mark
            flat[k] = f
            k += 1
    return flat[:k]


@_kernel
def scan_into_map(evidence: np.ndarray, occupied: np.ndarray, surface: np.ndarray,
                  c0: np.ndarray, c1: np.ndarray, c2: np.ndarray, bands: int,
                  d0: np.ndarray, d1: np.ndarray, d2: np.ndarray, stamp: np.ndarray,
                  origin_x: float, origin_y: float, resolution: float, room: int, x: float,
                  y: float, carved: np.ndarray, short: float, hits: np.ndarray,
                  labels: np.ndarray, guess: bool, widest: float, hit: int, passed: int,
                  most: int, least: int) -> int:
    """One scan into escape's map: what ``EscapeController._map`` does with its grid.

    ``carve(position, carved, short)``, ``mark(hits)`` and, with ``guess``, ``mark_segments``
    between neighbouring hits of one label apart by more than a cell and at most ``widest``
    [m], in that order, with the same cells and the same evidence, surface points and counts.
    ``bands`` is 1 or 3 (``c1, c2, d1, d2`` unused with 1); ``stamp`` the grid's scratch for
    :func:`_distinct` (cells taken in order of first sight, where NumPy sorts them: the same
    evidence and counts); ``room`` the margin in cells the grid keeps at its edge; ``hit,
    passed, most, least`` the evidence constants.

    Returns:
        How many times the map changed (the grid's ``version`` goes up by that), or -1, having
        changed nothing, when a cell of the scan lies too near the grid's edge (the grid must
        grow first) or a ray with a label has no finite hit: the NumPy form then does it.
    """
    ni, nj = evidence.shape
    # The cells of the carve's samples, as OccupancyGrid.carve takes them: the finite rays
    # longer than ``short``.
    kept = np.empty((carved.shape[0], 2))
    k = 0
    for e in range(carved.shape[0]):
        if (math.isfinite(carved[e, 0]) and math.isfinite(carved[e, 1])
                and math.hypot(carved[e, 0] - x, carved[e, 1] - y) > short):
            kept[k, 0], kept[k, 1] = carved[e, 0], carved[e, 1]
            k += 1
    carve_cells = np.empty((0, 2), dtype=np.int64)
    if k:
        carve_cells, _ = ray_cells(x, y, kept[:k], short, 0.7 * resolution, origin_x,
                                   origin_y, resolution)
    n_carve = len(carve_cells)
    # The cells of the finite hits, as OccupancyGrid.mark takes them.
    m = hits.shape[0]
    mark_cells = np.empty((max(m, 1), 2), dtype=np.int64)
    mark_points = np.empty((max(m, 1), 2))
    n_mark = 0
    for e in range(m):
        if math.isfinite(hits[e, 0]) and math.isfinite(hits[e, 1]):
            mark_points[n_mark, 0], mark_points[n_mark, 1] = hits[e, 0], hits[e, 1]
            mark_cells[n_mark, 0], mark_cells[n_mark, 1] = _cell_of(
                hits[e, 0], hits[e, 1], origin_x, origin_y, resolution)
            n_mark += 1
    # The guessed walls' samples, as _map and OccupancyGrid.mark_segments take them.
    starts = np.empty((max(m, 1), 2))
    stops = np.empty((max(m, 1), 2))
    n_seg = 0
    if guess:
        for e in range(m):
            f = (e + 1) % m
            if labels[e] >= 0 and labels[e] == labels[f]:
                if not (math.isfinite(hits[e, 0]) and math.isfinite(hits[e, 1])
                        and math.isfinite(hits[f, 0]) and math.isfinite(hits[f, 1])):
                    return -1  # a labelled ray that hit nothing: the NumPy form says what
                dx, dy = hits[f, 0] - hits[e, 0], hits[f, 1] - hits[e, 1]
                length2 = dx * dx + dy * dy
                if length2 > resolution * resolution and length2 <= widest * widest:
                    starts[n_seg, 0], starts[n_seg, 1] = hits[e, 0], hits[e, 1]
                    stops[n_seg, 0], stops[n_seg, 1] = hits[f, 0], hits[f, 1]
                    n_seg += 1
    steps = 0
    if n_seg:
        far = 0.0
        for e in range(n_seg):
            dx, dy = stops[e, 0] - starts[e, 0], stops[e, 1] - starts[e, 1]
            far = max(far, math.sqrt(dx * dx + dy * dy))
        steps = max(1, int(math.ceil(far / (0.5 * resolution))))
    n_guess = n_seg * (steps + 1)
    guess_cells = np.empty((max(n_guess, 1), 2), dtype=np.int64)
    guess_points = np.empty((max(n_guess, 1), 2))
    g = 0
    for e in range(n_seg):
        for s in range(steps + 1):
            t = 1.0 if s == steps else s * (1.0 / steps)
            px = starts[e, 0] + t * (stops[e, 0] - starts[e, 0])
            py = starts[e, 1] + t * (stops[e, 1] - starts[e, 1])
            guess_points[g, 0], guess_points[g, 1] = px, py
            guess_cells[g, 0], guess_cells[g, 1] = _cell_of(px, py, origin_x, origin_y,
                                                            resolution)
            g += 1
    if (_near_edge(carve_cells, n_carve, ni, nj, room)
            or _near_edge(mark_cells, n_mark, ni, nj, room)
            or _near_edge(guess_cells, n_guess, ni, nj, room)):
        return -1
    changes = 0
    # carve: the cells passed lose `passed`, unless a ray ended there.
    if n_carve:
        flat = _distinct(carve_cells, n_carve, nj, stamp)
        for f in flat:
            i, j = f // nj, f % nj
            value = int(evidence[i, j])
            if value < hit:
                evidence[i, j] = max(value - passed, least)
        changes += _settle(evidence, occupied, c0, c1, c2, bands, d0, d1, d2, flat)
    # mark: the hits' cells gain `hit` and keep the last hit as their surface point.
    if n_mark:
        for e in range(n_mark):
            i, j = mark_cells[e, 0], mark_cells[e, 1]
            surface[i, j, 0], surface[i, j, 1] = mark_points[e, 0], mark_points[e, 1]
        flat = _distinct(mark_cells, n_mark, nj, stamp)
        for f in flat:
            i, j = f // nj, f % nj
            evidence[i, j] = min(max(int(evidence[i, j]), 0) + hit, most)
        changes += _settle(evidence, occupied, c0, c1, c2, bands, d0, d1, d2, flat)
    # guess: unknown cells on the walls between hits become weakly occupied.
    if n_guess:
        unknown = np.zeros(n_guess, dtype=np.bool_)
        for e in range(n_guess):
            i, j = guess_cells[e, 0], guess_cells[e, 1]
            unknown[e] = evidence[i, j] == 0
        for e in range(n_guess):
            if unknown[e]:
                i, j = guess_cells[e, 0], guess_cells[e, 1]
                surface[i, j, 0], surface[i, j, 1] = guess_points[e, 0], guess_points[e, 1]
        chosen = guess_cells[:n_guess][unknown]
        if len(chosen):
            flat = _distinct(chosen, len(chosen), nj, stamp)
            for f in flat:
                evidence[f // nj, f % nj] = 1
            changes += _settle(evidence, occupied, c0, c1, c2, bands, d0, d1, d2, flat)
    return changes


@_kernel
def _window(x: float, y: float, reach: float, origin_x: float, origin_y: float,
            resolution: float, ni: int, nj: int) -> tuple[int, int, int, int]:
    """``OccupancyGrid._occupied_near``'s square of cells: rows ``lo_i:hi_i``, ``lo_j:hi_j``."""
    lo_i = max(int(math.floor((x - reach - origin_x) / resolution)), 0)
    lo_j = max(int(math.floor((y - reach - origin_y) / resolution)), 0)
    hi_i = min(int(math.ceil((x + reach - origin_x) / resolution)) + 1, ni)
    hi_j = min(int(math.ceil((y + reach - origin_y) / resolution)) + 1, nj)
    return lo_i, hi_i, lo_j, hi_j


@_kernel
def nearest_occupied(occupied: np.ndarray, x: float, y: float, reach: float, origin_x: float,
                     origin_y: float, resolution: float, sectors: int) -> np.ndarray:
    """:meth:`~apf_mj.nav.mapping.OccupancyGrid.nearest_occupied`: points (K, 2) [m]."""
    ni, nj = occupied.shape
    lo_i, hi_i, lo_j, hi_j = _window(x, y, reach, origin_x, origin_y, resolution, ni, nj)
    best = np.full(sectors, np.inf)
    where = np.empty((sectors, 2))
    for i in range(lo_i, hi_i):
        for j in range(lo_j, hi_j):
            if not occupied[i, j]:
                continue
            cx = origin_x + (i + 0.5) * resolution
            cy = origin_y + (j + 0.5) * resolution
            ox, oy = cx - x, cy - y
            distance = math.hypot(ox, oy)
            if not distance <= reach:
                continue
            sector = int((math.atan2(oy, ox) + math.pi) / (2 * math.pi) * sectors) % sectors
            if distance < best[sector]:
                best[sector] = distance
                where[sector, 0], where[sector, 1] = cx, cy
    count = 0
    for k in range(sectors):
        if best[k] < np.inf:
            count += 1
    out = np.empty((count, 2))
    count = 0
    for k in range(sectors):
        if best[k] < np.inf:
            out[count, 0], out[count, 1] = where[k, 0], where[k, 1]
            count += 1
    return out


@_kernel
def _flat_cell(x: float, y: float, origin_x: float, origin_y: float, resolution: float,
               ni: int, nj: int) -> int:
    """``OccupancyGrid.flat_cells`` of one point: its flat cell index, -1 off the grid."""
    a = math.floor((x - origin_x) / resolution)
    b = math.floor((y - origin_y) / resolution)
    if a >= 0 and b >= 0 and a < ni and b < nj:
        return int(a * nj + b)
    return -1


@_kernel
def known_points(occupied: np.ndarray, surface: np.ndarray, x: float, y: float, reach: float,
                 origin_x: float, origin_y: float, resolution: float, c: float, s: float,
                 hits: np.ndarray, map_slack: float) -> tuple[np.ndarray, np.ndarray]:
    """``EscapeController._known``'s points and radii, from the finite ``hits`` (K, 2) [m].

    The hits, then the surface points of the occupied cells within the square ``reach`` [m]
    of ``(x, y)`` in row-major order; a mapped point behind the heading (cosine ``c``, sine
    ``s``) in a cell no hit fell in gets radius ``map_slack`` [m].
    """
    ni, nj = occupied.shape
    lo_i, hi_i, lo_j, hi_j = _window(x, y, reach, origin_x, origin_y, resolution, ni, nj)
    count = 0
    for i in range(lo_i, hi_i):
        for j in range(lo_j, hi_j):
            if occupied[i, j]:
                count += 1
    k = hits.shape[0]
    points = np.empty((k + count, 2))
    slack = np.zeros(k + count)
    points[:k] = hits
    seen = np.empty(k, dtype=np.int64)
    for e in range(k):
        seen[e] = _flat_cell(hits[e, 0], hits[e, 1], origin_x, origin_y, resolution, ni, nj)
    seen.sort()
    n = k
    for i in range(lo_i, hi_i):
        for j in range(lo_j, hi_j):
            if not occupied[i, j]:
                continue
            px, py = surface[i, j, 0], surface[i, j, 1]
            points[n, 0], points[n, 1] = px, py
            if map_slack > 0 and (px - x) * c + (py - y) * s < 0.0:
                flat = _flat_cell(px, py, origin_x, origin_y, resolution, ni, nj)
                at = np.searchsorted(seen, flat)
                if not (at < k and seen[at] == flat):
                    slack[n] = map_slack
            n += 1
    return points, slack


# --- escape's update after its plan, fused --------------------------------------------------


@_kernel
def carrot(values: np.ndarray, occupied: np.ndarray, inner: np.ndarray, blocked: np.ndarray,
           x: float, y: float, gx: float, gy: float, origin_x: float, origin_y: float,
           resolution: float, lookahead: float, skip: float
           ) -> tuple[bool, float, float, float]:
    """``EscapeController._carrot`` once the plan is made: the carrot down the way.

    :func:`way` from ``(x, y)`` [m] for ``lookahead`` [m] down the filled navigation function
    ``values``; the carrot is the way's fourth cell, or its farthest cell past the first in
    plain sight (:func:`clear_line` from ``skip`` [m] out) of the ``inner`` comfort band's
    counts, else of the ``blocked`` counts; the goal ``(gx, gy)`` within ``lookahead``.

    Returns:
        Whether a way was found (with a finite remaining distance), the carrot [m] and the
        remaining distance to the goal [m].
    """
    cells, remaining = way(values, occupied, x, y, origin_x, origin_y, resolution, lookahead)
    k = len(cells)
    if k == 0 or not math.isfinite(remaining):
        return False, math.nan, math.nan, remaining
    points = np.empty((k, 2))
    for e in range(k):
        points[e, 0] = origin_x + (cells[e, 0] + 0.5) * resolution
        points[e, 1] = origin_y + (cells[e, 1] + 0.5) * resolution
    pick = min(k - 1, 3)
    for band in range(2):
        clear = clear_line(inner if band == 0 else blocked, x, y, points, origin_x, origin_y,
                           resolution, skip)
        last = -1
        for e in range(k):
            if clear[e]:
                last = e
        if last > 0:
            pick = last
            break
    cx, cy = points[pick, 0], points[pick, 1]
    dx, dy = gx - x, gy - y
    if math.sqrt(dx * dx + dy * dy) <= lookahead:
        cx, cy = gx, gy
    return True, cx, cy, remaining


@_kernel
def escape_steer(settings: Any, occupied: np.ndarray, surface: np.ndarray,
                 position: np.ndarray, yaw: np.ndarray, target: np.ndarray, goal: np.ndarray,
                 hits: np.ndarray, walls: float, sectors: int, map_reach: float,
                 map_slack: float, origin_x: float, origin_y: float, resolution: float,
                 previous: np.ndarray, dt: float, samples: int, grow_floor: float
                 ) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The rest of an escape's update toward ``target`` (2,) [m], in one call.

    What ``EscapeController`` does in Python once it follows its plan, in the same order on
    the same values: the unit pull toward ``target`` (``_toward``), the mapped walls within
    ``walls`` [m] in ``sectors`` directions grown by the outline (``_near_walls``:
    :func:`nearest_occupied`, :func:`grow`), the finite ``hits`` and the mapped points near
    (:func:`known_points`), and :func:`steer_update`. ``position`` and ``goal`` are (1, 2),
    ``yaw`` (1,), ``previous`` (1, 2); ``settings`` the controller's
    :class:`~apf_mj.nav.controller.SteerSettings`.

    Returns:
        The pull (x, y), the twist ``v``, ``omega`` (1,) each, the wheel speeds (1, 2)
        [rad/s] and the grown walls (M, 2) [m].
    """
    x, y = position[0, 0], position[0, 1]
    px, py = target[0] - x, target[1] - y
    length = math.sqrt(px * px + py * py)
    if length < 1e-9:
        px, py = goal[0, 0] - x, goal[0, 1] - y
        length = max(math.sqrt(px * px + py * py), 1e-9)
    ax, ay = px / length, py / length
    force = np.empty((1, 2))
    force[0, 0], force[0, 1] = ax + 0.0, ay + 0.0  # the field's total: the pull, no push
    remembered = nearest_occupied(occupied, x, y, walls, origin_x, origin_y, resolution,
                                  sectors)
    grown = grow_points(remembered, position, yaw, settings.outline, grow_floor)
    known, slack = known_points(occupied, surface, x, y, map_reach, origin_x, origin_y,
                                resolution, math.cos(yaw[0]), math.sin(yaw[0]),
                                _finite_rows(hits), map_slack)
    v, omega, out = steer(force, position, yaw, goal, grown, np.zeros(len(grown), dtype=np.intp),
                          KnownPoints(known, np.zeros(len(known), dtype=np.intp), slack),
                          previous, dt, settings)
    return ax, ay, v, omega, out, grown


TICK_MAPPED, TICK_DONE, TICK_GROW = 1, 0, -1
""":func:`escape_tick`'s answers: the scan is in the map and the rest is Python's (a plan is
due, or the plan shows no way); the whole update is done; nothing is done (the scan is the
NumPy form's to take, as :func:`scan_into_map` answers -1: the grid must grow for it first, or
a ray with a label hit nothing)."""


@_kernel
def escape_tick(evidence: np.ndarray, occupied: np.ndarray, surface: np.ndarray,
                c0: np.ndarray, c1: np.ndarray, c2: np.ndarray, bands: int, d0: np.ndarray,
                d1: np.ndarray, d2: np.ndarray, stamp: np.ndarray, origin_x: float,
                origin_y: float, resolution: float, room: int, hits: np.ndarray,
                labels: np.ndarray, guess: bool, carve_from: int, carve_every: int,
                widest: float, hit: int, passed: int, most: int, least: int,
                values: np.ndarray, inner: np.ndarray,
                unplanned: int, since: float, replan_period: float, min_replan: float,
                check_ahead: float, lookahead: float, settings: Any, x: float, y: float,
                yaw: float, gx: float, gy: float, radius: float, sectors: int,
                map_reach: float, map_slack: float, left: float, right: float, dt: float,
                samples: int, grow_floor: float
                ) -> tuple[int, int, float, float, float, float, float, float, float, float,
                           np.ndarray]:
    """An escape's whole update while it follows its plan, in one call.

    What ``EscapeController`` does one call at a time, in the same order on the same values:
    the scan into the map (:func:`scan_into_map`, the layout arguments as there; the carved
    rays are ``hits[carve_from::carve_every]``, none where ``carve_every`` is 0, and the rays
    stop ``2 * resolution`` short); whether a plan is due (the map changed, ``unplanned`` the
    grid's version less the plan's before this scan, and ``replan_period`` [s] has passed
    ``since`` the plan, or ``min_replan`` [s] has and :func:`way_blocked` within
    ``check_ahead`` [m]); the carrot (:func:`carrot`, ``inner`` the inner comfort band's
    counts, ``c0`` the inflation's, ``radius`` [m] the robot's); and :func:`escape_steer`
    toward it, the walls within ``radius + 1`` m in ``sectors`` directions; the robot at
    ``(x, y)`` [m] heading ``yaw`` [rad], the goal at ``(gx, gy)`` [m], the last wheel speeds
    ``left``, ``right`` [rad/s]; ``settings`` the controller's
    :class:`~apf_mj.nav.controller.SteerSettings`.

    Returns:
        The answer (:data:`TICK_DONE`, :data:`TICK_MAPPED` or :data:`TICK_GROW`), the map's
        changes, the carrot [m] and the pull (x, y), the twist ``v`` [m/s], ``omega``
        [rad/s], the wheel speeds [rad/s] and the grown walls (M, 2) [m]; past the changes,
        meaningful only with :data:`TICK_DONE`.
    """
    nan = math.nan
    carved = hits[carve_from::carve_every] if carve_every > 0 else hits[:0]
    changes = scan_into_map(evidence, occupied, surface, c0, c1, c2, bands, d0, d1, d2, stamp,
                            origin_x, origin_y, resolution, room, x, y, carved,
                            2.0 * resolution, hits, labels, guess, widest, hit, passed, most,
                            least)
    if changes < 0:
        return TICK_GROW, 0, nan, nan, nan, nan, nan, nan, nan, nan, np.zeros((0, 2))
    changed = unplanned + changes != 0
    i, j = _cell_of(x, y, origin_x, origin_y, resolution)
    if changed and (since >= replan_period or (
            since >= min_replan and way_blocked(values, c0, i, j, resolution, check_ahead))):
        return TICK_MAPPED, changes, nan, nan, nan, nan, nan, nan, nan, nan, np.zeros((0, 2))
    found, cx, cy, _ = carrot(values, occupied, inner, c0, x, y, gx, gy, origin_x, origin_y,
                              resolution, lookahead, radius)
    if not found:
        return TICK_MAPPED, changes, nan, nan, nan, nan, nan, nan, nan, nan, np.zeros((0, 2))
    target, position, goal = np.empty(2), np.empty((1, 2)), np.empty((1, 2))
    target[0], target[1] = cx, cy
    position[0, 0], position[0, 1] = x, y
    goal[0, 0], goal[0, 1] = gx, gy
    heading, previous = np.empty(1), np.empty((1, 2))
    heading[0], previous[0, 0], previous[0, 1] = yaw, left, right
    ax, ay, v, omega, wheels, walls = escape_steer(
        settings, occupied, surface, position, heading, target, goal, hits, radius + 1.0, sectors,
        map_reach, map_slack, origin_x, origin_y, resolution, previous, dt, samples,
        grow_floor)
    return TICK_DONE, changes, cx, cy, ax, ay, v[0], omega[0], wheels[0, 0], wheels[0, 1], walls
