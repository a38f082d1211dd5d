"""The fast march of escape's navigation function: travel costs over a grid, from one cell.

The cost ``T`` of a cell solves the eikonal equation ``|grad T| = 1 / F`` (``F`` the cell's
relative speed, 1 in the open): Sethian's fast marching method, first order on the four
neighbours. A cell's cost, from the cheapest accepted neighbour along each axis ``a <= b``
and ``h = dx / F``, is ``a + h`` where ``b - a >= h`` (the front comes along one axis) and
else the root of ``(T - a)^2 + (T - b)^2 = h^2``: ``(a + b + sqrt(2 h^2 - (a - b)^2)) / 2``
(never above ``a + h``, which its rounding could put it past).
Cells are accepted cheapest first (ties by their index in the flattened grid), each updating
its four neighbours; a blocked cell is never entered. The march stops at the first cell
dearer than ``narrow`` when that is > 0. With a window ``near``, the first cell it accepts
there has the window's cost ``L``; beyond ``L`` the march accepts only the cells whose cost
and straight line to the window add up to at most ``L + room`` (no way from the goal to the
window through a cell costs less: a cell is no cheaper than the way to it), and it stops at
``L + room``; but within ``keep`` of the window it accepts every cell up to ``L + room``, on
the way or off it. The costs up to ``L`` are those of a whole march; beyond it, the way to the
window and a band round it, no cheaper than a whole march's (but for rounding, in the last bit)
and the same but at the band's rim, where a cell may be costed without a neighbour that was left
out. The cells it did not accept cost inf.

A march need not start from nothing. It accepts cells cheapest first, and a cell's cost comes
from cheaper cells only, so where the grid changed since an earlier march (a cell's speed, or
whether it is blocked) nothing cheaper than the cheapest neighbour of a changed cell changed:
the new march may take those costs as they were (``prior`` below ``below``) and go on from
there. :class:`Marcher` keeps the last march of a changing grid for that, and finds ``below``.

The march is a kernel (:func:`march`), three times faster than scikit-fmm's second-order
march on the same grid; :func:`travel_time` checks its inputs and calls it. Cells as cheap as
each other may be accepted in any order, which changes no cost: a cell is dearer than each
neighbour its cost comes from, for speeds at which ``h^2`` does not underflow.
"""

from __future__ import annotations

import math
import operator
from typing import NamedTuple

import numpy as np

from apf_mj.nav.jit import kernel

Window = tuple[int, int, int, int]
"""Cells ``[i0, i1) x [j0, j1)`` of a grid."""

_NO_WINDOW: Window = (0, 0, 0, 0)
_NO_PRIOR = np.zeros((0, 0))


class Reach(NamedTuple):
    """How far a march goes (:func:`travel_time` says what each means).

    Attributes:
        narrow: The march stops beyond this cost [m]; 0 or less for no limit.
        i0: The window's first row of cells (clipped to the grid).
        i1: One past its last row; ``i0 == i1`` for no window.
        j0: Its first column.
        j1: One past its last column.
        room: Beyond the window's cheapest cost, how much more cost and straight line to it a
            cell may have to be accepted, and where the march stops [m].
        keep: Cells within this distance of the window [m] are accepted up to the room.
    """

    narrow: float
    i0: int
    i1: int
    j0: int
    j1: int
    room: float
    keep: float


def travel_time(speed: np.ndarray, blocked: np.ndarray, start: tuple[int, int], dx: float,
                narrow: float = 0.0, *, near: Window | None = None, room: float = 0.0,
                keep: float = 0.0, prior: np.ndarray | None = None, below: float = 0.0
                ) -> np.ndarray:
    """Travel cost [m] from cell ``start`` to every cell; inf where blocked or not reached.

    Args:
        speed: Relative speed of every cell (ni, nj), finite and > 0 [-].
        blocked: Cells never entered (ni, nj); ``start`` itself is not checked.
        start: The cell (i, j) of cost 0, two integers.
        dx: Cell size [m], finite and > 0.
        narrow: If > 0, the march stops beyond this cost [m]; 0 or less for no limit.
        near: If given, these cells (four integers, clipped to the grid): beyond their
            cheapest cost, the march accepts only the cells whose cost and straight line to
            them stay within ``room`` [m] of it (the module says how). It goes on as far as it
            may if it never reaches them.
        room: See ``near`` [m], finite and >= 0.
        keep: With ``near``, the cells within this distance of it [m] are all accepted up to
            the room, on the way or off it; finite and >= 0.
        prior: Costs [m] of an earlier march over the same cells from the same start (ni, nj),
            >= 0 or inf, those below ``below`` still right: they are taken as they are.
        below: See ``prior`` [m]; 0 (or no ``prior``) marches from the start alone.

    Raises:
        ValueError: The grids differ in shape, ``start`` lies outside them, a speed or ``dx``
            is not finite and > 0, ``narrow`` is NaN, ``near`` is not four integers, ``room``
            is not finite and >= 0, or ``prior`` holds a negative or NaN cost, or not 0 at the
            start.
    """
    speed, blocked, start, window = _checked(speed, blocked, start, dx, narrow, near, room,
                                             keep)
    reach = Reach(float(narrow), *window, float(room), float(keep))
    if prior is None or not below > 0:
        return march(speed, blocked, start[0], start[1], float(dx), reach, _NO_PRIOR, 0.0)
    prior = np.ascontiguousarray(prior, dtype=float)
    if prior.shape != speed.shape:
        raise ValueError(f"prior {prior.shape} and speed {speed.shape}: one grid")
    if prior.size and not prior.min() >= 0:
        raise ValueError("prior costs must be >= 0 (inf where not reached), not negative or NaN")
    if prior[start] != 0.0:
        raise ValueError(f"prior costs {prior[start]} at the start, not 0")
    return march(speed, blocked, start[0], start[1], float(dx), reach, prior, float(below))


def _checked(speed: np.ndarray, blocked: np.ndarray, start: tuple[int, int], dx: float,
             narrow: float, near: Window | None, room: float, keep: float = 0.0
             ) -> tuple[np.ndarray, np.ndarray, tuple[int, int], Window]:
    """:func:`travel_time`'s grids, start and window as it marches them, after its checks."""
    speed = np.ascontiguousarray(speed, dtype=float)
    blocked = np.ascontiguousarray(blocked, dtype=np.bool_)
    if speed.ndim != 2 or blocked.shape != speed.shape:
        raise ValueError(f"speed {speed.shape} and blocked {blocked.shape}: one 2-D grid")
    cell = _integers(start, 2, "start")
    if not (0 <= cell[0] < speed.shape[0] and 0 <= cell[1] < speed.shape[1]):
        raise ValueError(f"start {cell} lies outside the grid {speed.shape}")
    if not (0 < dx < math.inf and (speed.min() > 0 and speed.max() < math.inf)):
        raise ValueError("the cell size and every speed must be finite and > 0")
    if math.isnan(narrow):
        raise ValueError("narrow must be a number (0 or less for no limit), not NaN")
    if not 0 <= room < math.inf:
        raise ValueError(f"room must be finite and >= 0, got {room}")
    if not 0 <= keep < math.inf:
        raise ValueError(f"keep must be finite and >= 0, got {keep}")
    window = _NO_WINDOW
    if near is not None:
        i0, i1, j0, j1 = _integers(near, 4, "near")
        window = _clip((i0, i1, j0, j1), speed.shape)
    return speed, blocked, (cell[0], cell[1]), window


def _integers(values: object, count: int, name: str) -> tuple[int, ...]:
    """``values`` as ``count`` Python integers (NumPy's included)."""
    try:
        found = tuple(operator.index(v) for v in values)  # type: ignore[attr-defined]
    except TypeError:
        raise ValueError(f"{name} must be {count} integers, got {values!r}") from None
    if len(found) != count:
        raise ValueError(f"{name} must be {count} integers, got {values!r}")
    return found


def _clip(window: Window, shape: tuple[int, int]) -> Window:
    i0, i1, j0, j1 = window
    return (min(max(i0, 0), shape[0]), min(max(i1, 0), shape[0]),
            min(max(j0, 0), shape[1]), min(max(j1, 0), shape[1]))


@kernel
def _move_entry(values: np.ndarray, cells: np.ndarray, where: np.ndarray, source: int,
                target: int) -> None:
    """Move :func:`march`'s heap entry ``source`` into the hole at ``target``."""
    values[target], cells[target] = values[source], cells[source]
    where[cells[target]] = target


_DROPPED = -2
""":func:`march`'s mark (in ``where``) of a cell it will never accept."""
_ARITY = 4
""":func:`march`'s heap: children of each node (the code picks among exactly four)."""


@kernel
def _window_gap(i: int, j: int, wi0: int, wi1: int, wj0: int, wj1: int) -> float:
    """Cells from ``(i, j)`` to the nearest of the window ``[wi0, wi1) x [wj0, wj1)``."""
    di = wi0 - i if i < wi0 else i - wi1 + 1 if i >= wi1 else 0
    dj = wj0 - j if j < wj0 else j - wj1 + 1 if j >= wj1 else 0
    return math.sqrt(di * di + dj * dj)


@kernel
def march(speed: np.ndarray, blocked: np.ndarray, si: int, sj: int, dx: float, reach: Reach,
          prior: np.ndarray, below: float) -> np.ndarray:
    """:func:`travel_time` of checked inputs from cell ``(si, sj)``: the march itself.

    ``reach`` says how far it goes (its window clipped to the grid, empty for none), and
    ``prior`` is an empty array when there is none. The band is a 4-ary heap whose entries
    move: each cell has at most one entry, lowered in place when the cell's cost falls.
    Cells as cheap as each other may be accepted in any order: a cell's cost comes from
    cheaper cells only (it is dearer than each neighbour it is computed from), so the costs
    are the same. A cell left out beyond the window's cost is marked in ``where``
    (:data:`_DROPPED`) and never costed again. A node has four children: an entry sinks
    through half as many levels as in a binary heap, for about as many comparisons.
    """
    narrow, room, keep = reach.narrow, reach.room, reach.keep
    wi0, wi1, wj0, wj1 = reach.i0, reach.i1, reach.j0, reach.j1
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
            else:  # never above the one-sided cost (the module says why)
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


@kernel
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
""":func:`_unchanged_below` compares cells in runs of this many, each at once, before one by one."""


@kernel
def _unchanged_below(last_speed: np.ndarray, last_blocked: np.ndarray,
                     last_cost: np.ndarray, speed: np.ndarray, blocked: np.ndarray, si: int,
                     sj: int, went: float) -> float:
    """:func:`unchanged_below` of checked inputs, the shift ``(si, sj)``.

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


def unchanged_below(last_speed: np.ndarray, last_blocked: np.ndarray, last_cost: np.ndarray,
                    speed: np.ndarray, blocked: np.ndarray, shift: tuple[int, int],
                    went: float = math.inf) -> float:
    """The cost [m] below which a march's costs stand on a grid that changed since.

    The last march's grid (``last_*``, its costs ``last_cost``) lies at cells ``shift`` onward
    of the new one (``speed``, ``blocked``, as large or larger); cells the grid grew by count as
    changed. Nothing cheaper than the cheapest cost next to (or at) a changed cell changed, nor
    anything cheaper than ``went`` [m], the cost the last march stopped at (inf if it went as
    far as it could).

    Returns:
        That cost [m]; 0 where nothing stands.

    Raises:
        ValueError: The grids of either march differ in shape, or the last one does not lie
            within the new one at ``shift``.
    """
    si, sj = _integers(shift, 2, "shift")
    if not (last_speed.shape == last_blocked.shape == last_cost.shape and last_cost.ndim == 2
            and speed.shape == blocked.shape and speed.ndim == 2):
        raise ValueError(f"the last march's grids {last_speed.shape}, {last_blocked.shape}, "
                         f"{last_cost.shape} and the new {speed.shape}, {blocked.shape}: "
                         f"one 2-D shape each")
    if not (0 <= si and 0 <= sj and si + last_cost.shape[0] <= speed.shape[0]
            and sj + last_cost.shape[1] <= speed.shape[1]):
        raise ValueError(f"the last march's grid {last_cost.shape} at {(si, sj)} does not lie "
                         f"within the new one {speed.shape}")
    return float(_unchanged_below(last_speed, last_blocked, last_cost, speed, blocked, si, sj,
                                  float(went)))


class Marcher:
    """Marches over a grid that changes between them, each taking what the last left standing.

    A grid that grows keeps its cells at a new ``origin``: the last march's costs move with
    them, and the new cells count as changed (:func:`unchanged_below`). Anything else (another
    start or cell size, a grid that shrank) marches from nothing.
    """

    def __init__(self) -> None:
        self._last: tuple[np.ndarray, float, tuple[int, int], np.ndarray, np.ndarray,
                          np.ndarray, float] | None = None

    def forget(self) -> None:
        """The next march starts from nothing."""
        self._last = None

    def march(self, speed: np.ndarray, blocked: np.ndarray, start: tuple[int, int], dx: float,
              origin: np.ndarray, narrow: float = 0.0, near: Window | None = None,
              room: float = 0.0, keep: float = 0.0) -> np.ndarray:
        """:func:`travel_time` of these cells, whose cell ``(0, 0)`` lies at ``origin`` [m].

        The same costs as a march from nothing, bit for bit: a cell's cost in a march from
        nothing is the lesser of its one-sided cost from its cheapest accepted neighbour and its
        cost from the cheapest along each axis, whichever order they came in, and so it is in
        a march that takes over cells' costs. Raises as :func:`travel_time`, and for an
        ``origin`` that is not two finite numbers. The marcher keeps ``speed`` and
        ``blocked`` as they are given, for the next march: change neither after (make new ones).
        The costs it returns are its own as well, and read-only.
        """
        speed, blocked, start, window = _checked(speed, blocked, start, dx, narrow, near, room,
                                                 keep)
        origin = np.array(origin, dtype=float)
        if origin.shape != (2,) or not np.all(np.isfinite(origin)):
            raise ValueError(f"origin must be two finite numbers [m], got {origin.tolist()}")
        prior, below = self._prior(speed, blocked, start, dx, origin)
        cost = march(speed, blocked, start[0], start[1], float(dx),
                     Reach(float(narrow), *window, float(room), float(keep)), prior, below)
        went = narrow if narrow > 0 else math.inf
        if near is not None:
            # Beyond the window's cheapest cost the march dropped cells off the way to it: the
            # costs stand as a march from nothing would make them only up to that cost.
            i0, i1, j0, j1 = window
            least = float(cost[i0:i1, j0:j1].min()) if i0 < i1 and j0 < j1 else math.inf
            went = min(went, least)
        cost.flags.writeable = False
        self._last = (origin, dx, start, speed, blocked, cost, went)
        return cost

    def _prior(self, speed: np.ndarray, blocked: np.ndarray, start: tuple[int, int], dx: float,
               origin: np.ndarray) -> tuple[np.ndarray, float]:
        """The last march's costs on these cells, and the cost below which they still stand.

        An empty array and 0 where the last march is of no use.
        """
        if self._last is None:
            return _NO_PRIOR, 0.0
        last_origin, last_dx, last_start, last_speed, last_blocked, last_cost, went = self._last
        if dx != last_dx:
            return _NO_PRIOR, 0.0
        (ox, oy), (lx, ly) = origin.tolist(), last_origin.tolist()  # plain floats: cheaper
        si, sj = round((lx - ox) / dx), round((ly - oy) / dx)
        if (si < 0 or sj < 0 or si + last_cost.shape[0] > speed.shape[0]
                or sj + last_cost.shape[1] > speed.shape[1]
                or abs(ox + si * dx - lx) > 1e-9 * dx or abs(oy + sj * dx - ly) > 1e-9 * dx
                or (last_start[0] + si, last_start[1] + sj) != start):
            return _NO_PRIOR, 0.0
        below = unchanged_below(last_speed, last_blocked, last_cost, speed, blocked, (si, sj),
                                went)
        if (si, sj) == (0, 0) and last_cost.shape == speed.shape:
            return last_cost, below
        prior = np.full(speed.shape, math.inf)
        prior[si:si + last_cost.shape[0], sj:sj + last_cost.shape[1]] = last_cost
        return prior, below
