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

:func:`travel_time` is the readable form, in Python; :func:`apf_mj.nav.compiled.travel_time`
gives the same costs, bit for bit, three times faster than scikit-fmm's second-order march on
the same grid. (It may accept cells as cheap as each other in another order, which changes no
cost: a cell is dearer than each neighbour its cost comes from, for speeds at which ``h^2``
does not underflow.)
"""

from __future__ import annotations

import heapq
import math
import operator

import numpy as np

from apf_mj.nav import compiled

Window = tuple[int, int, int, int]
"""Cells ``[i0, i1) x [j0, j1)`` of a grid."""

_NO_WINDOW: Window = (0, 0, 0, 0)
_NO_PRIOR = np.zeros((0, 0))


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
    if prior is None or not below > 0:
        return _march(speed, blocked, start, dx, narrow, window, room, keep, _NO_PRIOR, 0.0)
    prior = np.ascontiguousarray(prior, dtype=float)
    if prior.shape != speed.shape:
        raise ValueError(f"prior {prior.shape} and speed {speed.shape}: one grid")
    if prior.size and not prior.min() >= 0:
        raise ValueError("prior costs must be >= 0 (inf where not reached), not negative or NaN")
    if prior[start] != 0.0:
        raise ValueError(f"prior costs {prior[start]} at the start, not 0")
    return _march(speed, blocked, start, dx, narrow, window, room, keep, prior, float(below))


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


def _march(speed: np.ndarray, blocked: np.ndarray, start: tuple[int, int], dx: float,
           narrow: float, window: Window, room: float, keep: float, prior: np.ndarray,
           below: float) -> np.ndarray:
    """:func:`travel_time` of checked inputs: the kernel's, or the reference's, march."""
    if compiled.enabled():
        return compiled.travel_time(speed, blocked, start[0], start[1], float(dx),
                                    float(narrow), *window, float(room), float(keep), prior,
                                    below)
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


def _clip(window: Window, shape: tuple[int, int]) -> Window:
    i0, i1, j0, j1 = window
    return (min(max(i0, 0), shape[0]), min(max(i1, 0), shape[0]),
            min(max(j0, 0), shape[1]), min(max(j1, 0), shape[1]))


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
    if compiled.enabled():
        return float(compiled.unchanged_below(last_speed, last_blocked, last_cost, speed,
                                              blocked, si, sj, float(went)))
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
        cost = _march(speed, blocked, start, dx, narrow, window, room, keep, prior, below)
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
