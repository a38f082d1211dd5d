"""The occupancy grid's evidence and walks on it, array at a time.

:class:`Grid` is an :class:`~apf_mj.nav.mapping.OccupancyGrid` that takes its scans, marks,
guesses and carves in NumPy; the functions are the grid's walks (the way down a navigation
function, lines of sight, the mapped points near the robot) and its plan's speeds and mask, in
NumPy, of any grid.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mj.nav.grid_cells import HIT, LEAST, MOST, PASS
from apf_mj.nav.mapping import OccupancyGrid, wall_labels

_NEIGHBOURS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])


class Grid(OccupancyGrid):
    """An occupancy grid whose evidence changes array at a time."""

    def mark(self, points: np.ndarray) -> int:
        """Ray ends at points (K, 2) [m]: their cells gain HIT; NaN rows are skipped."""
        cells, points = self._cells_of(points, with_points=True)
        if len(cells) == 0:
            return 0
        self.surface[cells[:, 0], cells[:, 1]] = points
        cells = self._unique(cells)
        value = self.evidence[cells[:, 0], cells[:, 1]].astype(np.int16)
        self.evidence[cells[:, 0], cells[:, 1]] = np.minimum(np.maximum(value, 0) + HIT, MOST)
        return self._settle(cells)

    def guess(self, points: np.ndarray) -> int:
        """Points (K, 2) [m] probably on an obstacle: unknown cells among them become occupied."""
        cells, points = self._cells_of(points, with_points=True)
        if len(cells) == 0:
            return 0
        unknown = self.evidence[cells[:, 0], cells[:, 1]] == 0
        self.surface[cells[unknown, 0], cells[unknown, 1]] = points[unknown]
        cells = self._unique(cells[unknown])
        self.evidence[cells[:, 0], cells[:, 1]] = 1
        return self._settle(cells)

    def carve(self, origin: np.ndarray, ends: np.ndarray, short: float) -> int:
        """Rays from ``origin`` (2,) to ``ends`` (K, 2) [m]: the cells they pass lose PASS."""
        ends = np.asarray(ends, dtype=float).reshape(-1, 2)
        ends = ends[np.all(np.isfinite(ends), axis=1)]
        if len(ends) == 0:
            return 0
        offsets = ends - origin
        lengths = np.hypot(offsets[:, 0], offsets[:, 1])
        keep = lengths > short
        if not keep.any():
            return 0
        offsets, lengths = offsets[keep], lengths[keep]
        step = 0.7 * self.resolution
        count = int(math.ceil(float(lengths.max() - short) / step)) + 1
        along = np.arange(count) * step  # (S,)
        inside = along[None, :] <= (lengths - short)[:, None]  # (K, S)
        direction = offsets / lengths[:, None]
        samples = origin + direction[:, None, :] * along[None, :, None]
        cells = self._cells_of(samples[inside])
        return self._pass_through(cells)

    def _pass_through(self, cells: np.ndarray) -> int:
        """Rays passed through ``cells`` (K, 2): they lose PASS, as :meth:`carve` says."""
        if len(cells) == 0:
            return 0
        cells = self._unique(cells)
        value = self.evidence[cells[:, 0], cells[:, 1]].astype(np.int16)
        # A cell a ray ended in stays: the world is static, and a ray grazing a wall at a
        # shallow angle passes through the wall's cells well before its own hit.
        seen = value >= HIT
        self.evidence[cells[:, 0], cells[:, 1]] = np.where(seen, value,
                                                           np.maximum(value - PASS, LEAST))
        return -self._settle(cells)

    def _unique(self, cells: np.ndarray) -> np.ndarray:
        """The distinct cells among ``cells`` (K, 2), by their flat index (a 1D sort is fast)."""
        flat = np.unique(cells[:, 0] * self.shape[1] + cells[:, 1])
        return np.stack((flat // self.shape[1], flat % self.shape[1]), axis=1)

    def _cells_of(self, points: np.ndarray, with_points: bool = False):
        """Cells of the finite points (K, 2) [m], growing the grid to hold them with room.

        With ``with_points``, also the finite points themselves, row for row.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        points = points[np.all(np.isfinite(points), axis=1)]
        cells = np.floor((points - self.origin) / self.resolution).astype(int)
        if len(points) and self._too_near_the_edge(cells):
            self.fit(points, self.inflation + self.comfort + 2 * self.resolution)
            cells = np.floor((points - self.origin) / self.resolution).astype(int)
        cells = cells.reshape(-1, 2)
        return (cells, points) if with_points else cells

    def _too_near_the_edge(self, cells: np.ndarray) -> bool:
        """Whether any of ``cells`` (K >= 1, 2) is too near the edge to grow its bands around it."""
        room = int(math.ceil((self.inflation + self.comfort) / self.resolution)) + 1
        return bool(cells.min() < room or np.any(cells.max(axis=0) >= np.array(self.shape) - room))

    def _settle(self, cells: np.ndarray) -> int:
        """Bring ``occupied`` and the counts up to date at ``cells`` after their evidence changed.

        Returns:
            Cells that became occupied less cells that stopped being occupied.
        """
        if len(cells) == 0:
            return 0
        now = self.evidence[cells[:, 0], cells[:, 1]] > 0
        was = self.occupied[cells[:, 0], cells[:, 1]]
        changed = now != was
        if not changed.any():
            return 0
        cells, sign = cells[changed], np.where(now[changed], 1, -1).astype(np.int16)
        self.occupied[cells[:, 0], cells[:, 1]] = now[changed]
        shape = np.array(self.shape)
        for disc, count in zip(self._discs, self._counts, strict=True):
            grown = (cells[:, None, :] + disc[None, :, :]).reshape(-1, 2)
            signs = np.repeat(sign, len(disc))
            inside = np.all((grown >= 0) & (grown < shape), axis=1)
            np.add.at(count, (grown[inside, 0], grown[inside, 1]), signs[inside])
        self.version += 1
        return int(sign.sum())

    def take_scan(self, origin: np.ndarray, carved: np.ndarray, short: float, hits: np.ndarray,
                  labels: np.ndarray | None, widest: float) -> None:
        """One scan: carve rays, mark their hits, and guess the walls between sparse rays."""
        carved = np.asarray(carved, dtype=float).reshape(-1, 2)
        hits = np.asarray(hits, dtype=float).reshape(-1, 2)
        _, guess = wall_labels(hits, labels)
        if len(carved):
            self.carve(origin, carved, short)
        self.mark(hits)
        if guess:
            assert labels is not None  # guess says so
            nxt = np.roll(np.arange(len(hits)), -1)
            # Rays with one label >= 0 both hit, so both points are finite.
            same = (labels >= 0) & (labels == labels[nxt])
            starts, ends = hits[same], hits[nxt][same]
            step = ends - starts
            length2 = np.einsum("ij,ij->i", step, step)
            near = (length2 > self.resolution ** 2) & (length2 <= widest ** 2)
            self.mark_segments(starts[near], ends[near])

    def mark_segments(self, starts: np.ndarray, ends: np.ndarray) -> int:
        """Guess the cells along segments ``starts[k] -> ends[k]`` (K, 2) [m] occupied."""
        starts = np.asarray(starts, dtype=float).reshape(-1, 2)
        ends = np.asarray(ends, dtype=float).reshape(-1, 2)
        if len(starts) == 0:
            return 0
        longest = float(np.max(np.linalg.norm(ends - starts, axis=1)))
        steps = max(1, int(math.ceil(longest / (0.5 * self.resolution))))
        t = np.linspace(0.0, 1.0, steps + 1)[None, :, None]
        samples = starts[:, None, :] + t * (ends - starts)[:, None, :]
        return self.guess(samples.reshape(-1, 2))


def speed(grid: OccupancyGrid) -> np.ndarray:
    """Relative travel speed of every cell: 1 in the open, slower near walls [-]."""
    speed = np.ones(grid.shape)
    if len(grid._counts) == 3:
        speed[grid._counts[2] > 0] = 0.5
        speed[grid._counts[1] > 0] = 0.25
    return speed


def planning_mask(grid: OccupancyGrid, goal: np.ndarray) -> tuple[np.ndarray, tuple[int, int]]:
    """The cells a plan to ``goal`` never enters (a new array), and the goal's cell.

    The grid grows to hold the goal first.
    """
    grid.fit(np.asarray(goal).reshape(1, 2), grid.inflation + grid.resolution)
    gi, gj = grid.cell(goal)
    mask = grid.blocked
    around = np.array([gi, gj]) + grid._discs[0]
    inside = np.all((around >= 0) & (around < np.array(grid.shape)), axis=1)
    around = around[inside]
    mask[around[:, 0], around[:, 1]] = grid.occupied[around[:, 0], around[:, 1]]
    mask[gi, gj] = False
    return mask, (gi, gj)


def way(grid: OccupancyGrid, distance: np.ndarray, start: np.ndarray,
        length: float) -> tuple[np.ndarray, float] | None:
    """The cells down the navigation function from ``start`` for about ``length`` [m].

    Returns:
        The centres of the cells passed, from the first (K, 2) [m], and the remaining
        distance to the goal from ``start`` [m]; None when nothing near ``start`` is
        reachable.
    """
    values = np.ma.filled(distance, np.inf)
    here = _nearest_reachable(grid, values, grid.cell(start))
    if here is None:
        return None
    remaining = float(values[here])
    travelled = float(np.linalg.norm(grid.centre(here) - start))
    shape = np.array(grid.shape)
    cells = [here]
    while travelled < length and values[here] > 0:
        around = np.array(here) + _NEIGHBOURS
        ok = np.all((around >= 0) & (around < shape), axis=1)
        around = around[ok]
        best = around[np.argmin(values[around[:, 0], around[:, 1]])]
        if values[best[0], best[1]] >= values[here]:
            break
        travelled += grid.resolution * float(np.hypot(*(best - np.array(here))))
        here = (int(best[0]), int(best[1]))
        cells.append(here)
    return grid.origin + (np.array(cells, dtype=float) + 0.5) * grid.resolution, remaining


def _nearest_reachable(grid: OccupancyGrid, values: np.ndarray,
                       cell: tuple[int, int]) -> tuple[int, int] | None:
    """The nearest reachable cell (finite ``values``) in sight of ``cell``, within 2 m.

    Nearest by the square distance between cells, the first in row-major order among
    equals; in sight when no occupied cell lies on the line between their centres.
    """
    i, j = cell
    ni, nj = grid.shape
    for radius in range(0, max(ni, nj)):
        lo_i, hi_i = max(i - radius, 0), min(i + radius + 1, ni)
        lo_j, hi_j = max(j - radius, 0), min(j + radius + 1, nj)
        if lo_i >= hi_i or lo_j >= hi_j:
            continue
        window = values[lo_i:hi_i, lo_j:hi_j]
        finite = np.isfinite(window).ravel()
        if finite.any():
            cost = _ring_cost(window.shape, i - lo_i, j - lo_j).ravel()
            order = np.flatnonzero(finite)
            order = order[np.argsort(cost[order], kind="stable")]
            for flat in order:
                a, b = lo_i + int(flat) // window.shape[1], lo_j + int(flat) % window.shape[1]
                if (a, b) == (i, j) or _in_sight(grid, i, j, a, b):
                    return a, b
        if radius * grid.resolution > 2.0:
            return None
    return None


def _in_sight(grid: OccupancyGrid, i0: int, j0: int, i1: int, j1: int) -> bool:
    """Whether no occupied cell lies on the line between the centres of two cells.

    Sampled every half cell, the first cell's own excluded; cells off the grid are free.
    """
    di, dj = i1 - i0, j1 - j0
    count = int(math.ceil(2 * max(abs(di), abs(dj))))
    if count == 0:
        return True
    t = np.arange(1, count + 1) / count
    a = np.floor(i0 + 0.5 + t * di).astype(int)
    b = np.floor(j0 + 0.5 + t * dj).astype(int)
    ni, nj = grid.shape
    inside = (a >= 0) & (a < ni) & (b >= 0) & (b < nj)
    return not grid.occupied[a[inside], b[inside]].any()


def _ring_cost(shape: tuple[int, int], ci: int, cj: int) -> np.ndarray:
    ii, jj = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    return (ii - ci) ** 2 + (jj - cj) ** 2


def clear_line(grid: OccupancyGrid, start: np.ndarray, ends: np.ndarray, skip: float = 0.0,
               band: int = 0) -> np.ndarray:
    """Whether the straight line from ``start`` to each of ``ends`` (K, 2) misses blocked cells.

    Returns:
        One flag per end, shape (K,).
    """
    ends = np.asarray(ends, dtype=float).reshape(-1, 2)
    band_counts = grid.band_counts(band)
    offsets = ends - start
    lengths = np.hypot(offsets[:, 0], offsets[:, 1])
    step = 0.5 * grid.resolution
    count = int(math.ceil(float(lengths.max(initial=0.0)) / step)) + 1
    along = np.arange(count) * step
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(lengths[:, None] > 0, offsets / lengths[:, None], 0.0)
    samples = start + unit[:, None, :] * along[None, :, None]  # (K, S, 2)
    checked = (along[None, :] >= skip) & (along[None, :] <= lengths[:, None])
    cells = np.floor((samples - grid.origin) / grid.resolution).astype(int)
    inside = np.all((cells >= 0) & (cells < np.array(grid.shape)), axis=2)
    cells = np.where(inside[..., None], cells, 0)
    hit = (band_counts[cells[..., 0], cells[..., 1]] > 0) & inside & checked
    return ~hit.any(axis=1)


def _occupied_near(grid: OccupancyGrid, position: np.ndarray, reach: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Indices (i, j) of the occupied cells within ``reach`` [m] of ``position`` (a square)."""
    res = grid.resolution
    lo = np.maximum(np.floor((position - reach - grid.origin) / res).astype(int), 0)
    hi = np.minimum(np.ceil((position + reach - grid.origin) / res).astype(int) + 1,
                    np.array(grid.shape))
    if np.any(lo >= hi):
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    ii, jj = np.nonzero(grid.occupied[lo[0]:hi[0], lo[1]:hi[1]])
    return ii + lo[0], jj + lo[1]


def nearest_occupied(grid: OccupancyGrid, position: np.ndarray, reach: float,
                     sectors: int = 16) -> np.ndarray:
    """The nearest occupied cell centre in each of ``sectors`` directions within ``reach``.

    Returns:
        Points (K, 2) [m], K <= ``sectors``.
    """
    ii, jj = _occupied_near(grid, position, reach)
    if len(ii) == 0:
        return np.zeros((0, 2))
    centres = grid.origin + (np.c_[ii, jj] + 0.5) * grid.resolution
    offsets = centres - position
    distance = np.hypot(offsets[:, 0], offsets[:, 1])
    near = distance <= reach
    if not near.any():
        return np.zeros((0, 2))
    centres, offsets, distance = centres[near], offsets[near], distance[near]
    sector = ((np.arctan2(offsets[:, 1], offsets[:, 0]) + math.pi)
              / (2 * math.pi) * sectors).astype(int) % sectors
    order = np.lexsort((distance, sector))
    first = np.r_[True, np.diff(sector[order]) != 0]
    return centres[order[first]]


def points_near(grid: OccupancyGrid, position: np.ndarray, reach: float) -> np.ndarray:
    """Where the occupied cells within ``reach`` [m] of ``position`` were seen, (K, 2) [m]."""
    ii, jj = _occupied_near(grid, position, reach)
    return grid.surface[ii, jj]


def flat_cells(grid: OccupancyGrid, points: np.ndarray) -> np.ndarray:
    """Flat index of the cell of each point (K, 2) [m]; points off the grid give -1."""
    cells = np.floor((np.asarray(points, dtype=float).reshape(-1, 2) - grid.origin)
                     / grid.resolution)
    inside = np.all((cells >= 0) & (cells < np.array(grid.shape)), axis=1)
    flat = cells[:, 0] * grid.shape[1] + cells[:, 1]
    return np.where(inside, flat, -1).astype(np.intp)


def known_points(grid: OccupancyGrid, position: np.ndarray, yaw: float, hits: np.ndarray,
                 map_reach: float, map_slack: float) -> tuple[np.ndarray, np.ndarray]:
    """The finite ray ``hits`` (K, 2) [m] and the mapped points near; remembered ones behind.

    What ``EscapeController._known`` gives: a mapped point behind the robot that this scan did
    not hit again is a disc of radius ``map_slack`` [m].
    """
    mapped = points_near(grid, position, map_reach)
    slack = np.zeros(len(hits) + len(mapped))
    if map_slack > 0 and len(mapped):
        offsets = mapped - position
        behind = offsets[:, 0] * math.cos(yaw) + offsets[:, 1] * math.sin(yaw) < 0.0
        seen = np.isin(flat_cells(grid, mapped), flat_cells(grid, hits))
        slack[len(hits):] = np.where(behind & ~seen, map_slack, 0.0)
    return np.concatenate([hits, mapped]), slack


def way_blocked(grid: OccupancyGrid, values: np.ndarray, position: np.ndarray,
                check_ahead: float) -> bool:
    """Whether the way ahead down the plan ``values`` crosses a cell blocked since."""
    here = grid.cell(position)
    shape = np.array(grid.shape)
    if not (0 <= here[0] < shape[0] and 0 <= here[1] < shape[1]):
        return True
    blocked = grid.blocked
    start_blocked = bool(blocked[here])
    travelled = 0.0
    while travelled < check_ahead and values[here] > 0:
        around = np.array(here) + np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1),
                                            (1, -1), (1, 0), (1, 1)])
        around = around[np.all((around >= 0) & (around < shape), axis=1)]
        best = around[np.argmin(values[around[:, 0], around[:, 1]])]
        if values[best[0], best[1]] >= values[here]:
            return not np.isfinite(values[here])
        here = (int(best[0]), int(best[1]))
        travelled += grid.resolution
        if blocked[here] and not start_blocked:
            return True
    return False


def tightest_gap(grid: OccupancyGrid, way: np.ndarray, reach: float, hits: np.ndarray
                 ) -> tuple[int, np.ndarray | None]:
    """The narrowest gap on ``way`` (K, 2) [m] bounded within ``reach`` on both sides, its middle.

    The surfaces of every occupied cell and the finite ``hits`` within a cell along the way's
    direction (from the point before to the point after) of a point of it, split by side.

    Returns:
        The gap's index on the way, -1 for none, and its middle (2,) [m] (None for none).
    """
    points = np.concatenate([grid.surface[grid.occupied].reshape(-1, 2),
                             hits[np.isfinite(hits).all(axis=1)]])
    best, at, middle = math.inf, -1, None
    for e in range(len(way)):
        direction = way[min(e + 1, len(way) - 1)] - way[max(e - 1, 0)]
        if np.hypot(*direction) < 1e-9:
            continue
        direction = direction / np.hypot(*direction)
        offsets = points - way[e]
        near = np.abs(offsets @ direction) <= grid.resolution
        across = direction[0] * offsets[near, 1] - direction[1] * offsets[near, 0]
        left = across[across > 0].min(initial=math.inf)
        right = (-across[across <= 0]).min(initial=math.inf)
        if left <= reach and right <= reach and left + right < best:
            best, at = left + right, e
            middle = way[e] + 0.5 * (left - right) * np.array([-direction[1], direction[0]])
    return at, middle
