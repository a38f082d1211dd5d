"""Walks on the occupancy grid: the way down a navigation function, lines, mapped points near.

- :func:`way`: the cells down the navigation function (travel costs, inf where unreachable)
  from the nearest reachable cell in sight of the start, and :func:`way_blocked`, whether the
  way ahead crosses a cell blocked since the plan;
- :func:`clear_line`: whether straight lines miss the blocked cells (or a comfort band);
- :func:`nearest_occupied` and :func:`known_points`: the mapped obstacles near the robot, as
  the brake and the safety layer see them.

Each takes the grid as :class:`~apf_mj.nav.grid_cells.GridArrays`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from apf_mj.nav.grid_cells import GridArrays, cell_at, cell_of, cell_window
from apf_mj.nav.jit import kernel

_STEPS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])
"""The eight neighbours of a cell, in the order the first of equals is taken."""


@kernel
def _in_sight(occupied: np.ndarray, i0: int, j0: int, i1: int, j1: int) -> bool:
    """Whether no occupied cell lies on the line between the centres of two cells.

    Sampled every half cell, the first cell's own excluded; cells off the grid are free.
    """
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


@kernel
def _nearest_reachable(values: np.ndarray, occupied: np.ndarray, i: int, j: int,
                       resolution: float) -> tuple[int, int]:
    """The nearest reachable cell (finite ``values``) in sight of cell ``(i, j)``, within 2 m.

    Nearest by the square distance between cells, the first in row-major order among equals;
    in sight when no occupied cell lies on the line between their centres (:func:`_in_sight`).
    A robot standing in a wall's margin, its own cell blocked, thus goes on from its side of
    the wall, never from a cell beyond it. ``(-1, -1)`` when there is none.
    """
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
            order = np.argsort(rings[:n], kind="mergesort")  # stable: row-major among equals
            for k in order:
                a = lo_i + flats[k] // (hi_j - lo_j)
                b = lo_j + flats[k] % (hi_j - lo_j)
                if (a == i and b == j) or _in_sight(occupied, i, j, a, b):
                    return a, b
        if radius * resolution > 2.0:
            return -1, -1
    return -1, -1


@kernel
def _downhill(values: np.ndarray, i: int, j: int) -> tuple[int, int]:
    """The cheapest neighbour of cell ``(i, j)`` inside the grid, the first of equals."""
    ni, nj = values.shape
    bi, bj = -1, -1
    for k in range(8):
        a, b = i + _STEPS[k, 0], j + _STEPS[k, 1]
        if 0 <= a < ni and 0 <= b < nj and (bi < 0 or values[a, b] < values[bi, bj]):
            bi, bj = a, b
    return bi, bj


@kernel
def way(grid: GridArrays, values: np.ndarray, x: float, y: float, length: float
        ) -> tuple[np.ndarray, float]:
    """The cells down the navigation function ``values`` from ``(x, y)`` for about ``length``.

    ``values`` are the grid's travel costs [m], inf where unreachable. The way begins at the
    nearest reachable cell in sight of the start's (:func:`_nearest_reachable`) and steps to
    the cheapest of the eight neighbours while that is cheaper, until it has gone ``length``
    [m] from the start or reached the goal (cost 0).

    Returns:
        The cells passed (K, 2), none when nothing near the start is reachable, and the
        remaining distance to the goal from the first [m].
    """
    resolution = grid.resolution
    ci, cj = cell_of(grid, x, y)
    i, j = _nearest_reachable(values, grid.occupied, ci, cj, resolution)
    if i < 0:
        return np.empty((0, 2), dtype=np.int64), math.inf
    remaining = values[i, j]
    dx = grid.origin_x + (i + 0.5) * resolution - x
    dy = grid.origin_y + (j + 0.5) * resolution - y
    travelled = math.sqrt(dx * dx + dy * dy)
    # No way passes a cell twice (each step is downhill): at most every cell, however long.
    most = int(math.ceil(min(max(length - travelled, 0.0) / resolution,
                             float(values.size)))) + 2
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


@kernel
def way_blocked(grid: GridArrays, values: np.ndarray, i: int, j: int, check_ahead: float
                ) -> bool:
    """Whether the way down ``values`` from cell ``(i, j)`` crosses a cell blocked since.

    Down the cheapest neighbours for ``check_ahead`` [m] (a cell a step): blocked when a cell
    on the way is blocked (the grid's inflation) and the start's is not, when the way stops
    short of the goal where the cost is not finite, or when the start is off the grid.
    """
    counts, resolution = grid.inflated, grid.resolution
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


@kernel
def clear_line(grid: GridArrays, band: int, x: float, y: float, ends: np.ndarray,
               skip: float) -> np.ndarray:
    """Whether the straight line from ``(x, y)`` to each of ``ends`` (K, 2) misses blocked cells.

    Sampled every half cell from ``skip`` [m] out (the robot may stand in a margin) to the
    end. With ``band`` 1 or 2 (and comfort bands), the line must also keep out of the inner
    or outer comfort band; cells off the grid are free.

    Returns:
        One flag per end (K,).
    """
    counts = grid.inner if band == 1 else grid.outer if band == 2 else grid.inflated
    origin_x, origin_y, resolution = grid.origin_x, grid.origin_y, grid.resolution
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
            a, b = cell_at(x + ux * along, y + uy * along, origin_x, origin_y, resolution)
            if 0 <= a < ni and 0 <= b < nj and counts[a, b] > 0:
                clear[e] = False
                break
    return clear


@kernel
def nearest_occupied(grid: GridArrays, x: float, y: float, reach: float, sectors: int
                     ) -> np.ndarray:
    """The nearest occupied cell centre in each of ``sectors`` directions within ``reach``.

    Directions from ``(x, y)`` [m], the first sector from -pi; each contributes at most one
    point, so a long wall near the robot acts like a few obstacles, not like every cell of it.

    Returns:
        Points (K, 2) [m], K <= ``sectors``, by sector.
    """
    occupied, origin_x, origin_y = grid.occupied, grid.origin_x, grid.origin_y
    resolution = grid.resolution
    lo_i, hi_i, lo_j, hi_j = cell_window(grid, x, y, reach)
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


@kernel
def _flat_cell(x: float, y: float, origin_x: float, origin_y: float, resolution: float,
               ni: int, nj: int) -> int:
    """The flat index of the cell of ``(x, y)`` [m] in a grid of ``(ni, nj)`` cells; -1 off it.

    The grid's lower corner is at ``(origin_x, origin_y)`` [m], its cells ``resolution`` [m]
    wide.
    """
    a = math.floor((x - origin_x) / resolution)
    b = math.floor((y - origin_y) / resolution)
    if a >= 0 and b >= 0 and a < ni and b < nj:
        return int(a * nj + b)
    return -1


@kernel
def _past_view(cx: float, cy: float, resolution: float, eye_x: float, eye_y: float, c: float,
               s: float, half_angle: float) -> bool:
    """Whether the cell centred on ``(cx, cy)`` [m] reaches past the edge of the rays' view.

    The rays look from ``(eye_x, eye_y)`` [m] round the heading of cosine ``c`` and sine
    ``s``, out to ``half_angle`` [rad] either side; the cell is ``resolution`` [m] wide. A
    ring's view (``half_angle`` pi) has no edge.
    """
    if half_angle >= math.pi:
        return False
    dx, dy = cx - eye_x, cy - eye_y
    distance = math.hypot(dx, dy)
    corner = resolution * math.sqrt(0.5)  # the cell's half diagonal
    if distance <= corner:
        return True
    bearing = abs(math.atan2(-s * dx + c * dy, c * dx + s * dy))
    return bearing + math.asin(corner / distance) > half_angle


@kernel
def known_points(grid: GridArrays, x: float, y: float, reach: float, c: float, s: float,
                 hits: np.ndarray, map_slack: float, view: Any) -> tuple[np.ndarray, np.ndarray]:
    """The ray ``hits`` (K, 2) [m], finite, and the mapped points near; remembered ones behind.

    The hits, then the surface points of the occupied cells within the square ``reach`` [m]
    of ``(x, y)`` in row-major order. A mapped point behind the heading (cosine ``c``, sine
    ``s``) stands for a disc of radius ``map_slack`` [m] where no hit fell in its cell, or
    where its cell reaches past the edge of the rays' ``view``
    (:class:`~apf_mj.nav.perception.View`): a hit of the cell's part in sight says nothing
    of the part behind, where a wall's end may be.

    Returns:
        The points (K + M, 2) [m] and their radii (K + M,) [m].
    """
    occupied, surface = grid.occupied, grid.surface
    origin_x, origin_y, resolution = grid.origin_x, grid.origin_y, grid.resolution
    ni, nj = occupied.shape
    lo_i, hi_i, lo_j, hi_j = cell_window(grid, x, y, reach)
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
    origin, sideways, half_angle = view[0], view[1], view[2]
    eye_x, eye_y = x + c * origin - s * sideways, y + s * origin + c * sideways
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
                if not (at < k and seen[at] == flat) or _past_view(
                        origin_x + (i + 0.5) * resolution, origin_y + (j + 0.5) * resolution,
                        resolution, eye_x, eye_y, c, s, half_angle):
                    slack[n] = map_slack
            n += 1
    return points, slack


@kernel
def _on_trail(px: float, py: float, trail: np.ndarray, half_length: float, half_width: float,
              rectangle: bool) -> bool:
    """Whether ``(px, py)`` [m] lies inside the outline at any of the ``trail``'s poses."""
    for k in range(trail.shape[0]):
        dx, dy = px - trail[k, 0], py - trail[k, 1]
        c, s = math.cos(trail[k, 2]), math.sin(trail[k, 2])
        if rectangle:
            if abs(c * dx + s * dy) <= half_length and abs(-s * dx + c * dy) <= half_width:
                return True
        elif dx * dx + dy * dy <= half_length * half_length:
            return True
    return False


@kernel
def seen_behind(grid: GridArrays, x: float, y: float, c: float, s: float, half_length: float,
                half_width: float, rectangle: bool, reach: float, trail: np.ndarray) -> float:
    """How far behind the outline the ground it would sweep backing has all been seen [m].

    The outline is centred at ``(x, y)`` [m], heading ``(c, s)`` (its yaw's cosine and sine),
    ``half_length`` and ``half_width`` [m] (a circle's radius both). The strip behind its back
    edge, as wide as the outline, is walked from the back edge out to ``reach`` [m], every half
    cell along and across. A sample's ground has been seen if its cell has (free, crossed by a
    ray, or occupied) or if the robot's own outline covered it at a pose of its ``trail``
    (K, 3) (x, y [m], yaw [rad]). An occupied cell ends its line of the walk, since the robot
    cannot back past it (the safety layer stops it there). A cell never seen, or off the grid,
    ends the walk: behind a robot whose rays do not look back lies what it has not seen.
    """
    origin_x, origin_y, resolution = grid.origin_x, grid.origin_y, grid.resolution
    evidence = grid.evidence
    ni, nj = evidence.shape
    step = 0.5 * resolution
    along = int(math.ceil(reach / step))
    across = int(math.ceil(2.0 * half_width / step))
    ended = np.zeros(across + 1, dtype=np.bool_)
    for a in range(along + 1):
        back = min(a * step, reach)
        for b in range(across + 1):
            if ended[b]:
                continue
            side = -half_width + min(b * step, 2.0 * half_width)
            px = x - c * (half_length + back) - s * side
            py = y - s * (half_length + back) + c * side
            i, j = cell_at(px, py, origin_x, origin_y, resolution)
            on = 0 <= i < ni and 0 <= j < nj
            if on and evidence[i, j] > 0:
                ended[b] = True
            elif not (on and evidence[i, j] < 0) and not _on_trail(
                    px, py, trail, half_length, half_width, rectangle):
                return max(back - step, 0.0)
    return reach
