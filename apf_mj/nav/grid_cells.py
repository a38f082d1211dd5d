"""An occupancy grid's cells as its kernels take them, and the evidence that settles them.

:class:`GridArrays` is the grid (:class:`~apf_mj.nav.mapping.OccupancyGrid`) as one record:
its arrays, the discs its bands are grown by, and where its cells lie. Each cell holds evidence
(:data:`HIT`, :data:`PASS`, between :data:`LEAST` and :data:`MOST`); a cell with positive
evidence is occupied. :func:`settle` brings a cell's ``occupied`` flag and the counts of
occupied cells around it (the inflation and the two comfort bands) up to date after its
evidence changed.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from apf_mj.nav.jit import kernel

HIT = 3
"""Evidence a ray's end adds to its cell."""
PASS = 1
"""Evidence a ray passing through a cell takes away."""
MOST, LEAST = 9, -3
"""Bounds of a cell's evidence: a wall seen for long is not carved away by one grazing ray."""


def disc_offsets(radius_cells: float) -> np.ndarray:
    """The offsets (K, 2) of the cells whose centres lie within ``radius_cells`` of a cell's.

    Row by row (the first offset, then the second, ascending); ``(0, 0)`` alone for a radius
    under one cell.
    """
    r = int(math.ceil(radius_cells))
    dx, dy = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
    keep = dx**2 + dy**2 <= radius_cells**2
    return np.stack([dx[keep], dy[keep]], axis=1)


def band_discs(inflation: float, comfort: float, resolution: float) -> list[np.ndarray]:
    """The discs of offsets a grid grows its occupied cells by: the inflation's, then bands'.

    The inflation's disc (``inflation`` [m]) first; with a ``comfort`` [m] above 0, the
    discs of the inflation plus half of it and plus all of it after; cells of ``resolution``
    [m] (:func:`disc_offsets`).
    """
    reaches = [inflation] + ([inflation + 0.5 * comfort, inflation + comfort]
                             if comfort > 0 else [])
    return [disc_offsets(reach / resolution) for reach in reaches]


class GridArrays(NamedTuple):
    """An occupancy grid as its kernels take it: the arrays of its ``(ni, nj)`` cells and more.

    Cell ``(i, j)`` covers ``origin + resolution * [i, i+1) x [j, j+1)``. The record is made
    again whenever the grid grows (new arrays, a new origin); the kernels change its arrays in
    place.

    Attributes:
        evidence: Each cell's evidence (ni, nj), int8, :data:`LEAST` to :data:`MOST`.
        occupied: Whether each cell's evidence is > 0 (ni, nj), bool.
        surface: Where each occupied cell was last seen (ni, nj, 2) [m].
        inflated: Occupied cells within the inflation of each cell (ni, nj), int16; > 0 is
            blocked.
        inner: The same within the inner comfort band; the inflation's own array without
            comfort bands.
        outer: The same within the outer comfort band; the inflation's own array without
            comfort bands.
        bands: 3 with comfort bands, else 1 (``inner`` and ``outer`` are then ``inflated``).
        disc: The cell offsets (K, 2) within the inflation, int64.
        inner_disc: The offsets within the inner band (``disc`` without bands).
        outer_disc: The offsets within the outer band (``disc`` without bands).
        seen: Scratch of cells seen (ni * nj + 1), int32: see :func:`distinct`.
        origin_x: The grid's lower corner, x [m].
        origin_y: The grid's lower corner, y [m].
        resolution: Cell size [m].
        room: The margin in cells a cell needs from the grid's edge to grow its bands.
    """

    evidence: np.ndarray
    occupied: np.ndarray
    surface: np.ndarray
    inflated: np.ndarray
    inner: np.ndarray
    outer: np.ndarray
    bands: int
    disc: np.ndarray
    inner_disc: np.ndarray
    outer_disc: np.ndarray
    seen: np.ndarray
    origin_x: float
    origin_y: float
    resolution: float
    room: int


@kernel
def cell_at(x: float, y: float, origin_x: float, origin_y: float, resolution: float
            ) -> tuple[int, int]:
    """The cell ``(i, j)`` holding ``(x, y)`` [m], on the grid or off it.

    Of a grid whose lower corner is at ``(origin_x, origin_y)`` [m], its cells ``resolution``
    [m] wide. The kernels' loops call this with the grid's numbers taken out of the record
    once, before the loop.
    """
    return (int(math.floor((x - origin_x) / resolution)),
            int(math.floor((y - origin_y) / resolution)))


@kernel
def cell_of(grid: GridArrays, x: float, y: float) -> tuple[int, int]:
    """The cell ``(i, j)`` of ``grid`` holding the point ``(x, y)`` [m], on the grid or off it."""
    return cell_at(x, y, grid.origin_x, grid.origin_y, grid.resolution)


@kernel
def cell_window(grid: GridArrays, x: float, y: float, reach: float) -> tuple[int, int, int, int]:
    """The cells of the square ``reach`` [m] about ``(x, y)``: ``lo_i:hi_i``, ``lo_j:hi_j``."""
    ni, nj = grid.occupied.shape
    origin_x, origin_y, resolution = grid.origin_x, grid.origin_y, grid.resolution
    lo_i = max(int(math.floor((x - reach - origin_x) / resolution)), 0)
    lo_j = max(int(math.floor((y - reach - origin_y) / resolution)), 0)
    hi_i = min(int(math.ceil((x + reach - origin_x) / resolution)) + 1, ni)
    hi_j = min(int(math.ceil((y + reach - origin_y) / resolution)) + 1, nj)
    return lo_i, hi_i, lo_j, hi_j


@kernel
def cells_of(grid: GridArrays, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cells (K, 2) of the finite rows of ``points`` (N, 2) [m], and those rows (K, 2)."""
    origin_x, origin_y, resolution = grid.origin_x, grid.origin_y, grid.resolution
    cells = np.empty((points.shape[0], 2), dtype=np.int64)
    kept = np.empty((points.shape[0], 2))
    n = 0
    for e in range(points.shape[0]):
        if math.isfinite(points[e, 0]) and math.isfinite(points[e, 1]):
            kept[n, 0], kept[n, 1] = points[e, 0], points[e, 1]
            cells[n, 0], cells[n, 1] = cell_at(points[e, 0], points[e, 1], origin_x, origin_y,
                                               resolution)
            n += 1
    return cells[:n], kept[:n]


@kernel
def near_edge(grid: GridArrays, cells: np.ndarray) -> bool:
    """Whether any of ``cells`` (K, 2) lies within ``grid.room`` cells of the edge, or off it."""
    ni, nj = grid.evidence.shape
    room = grid.room
    for k in range(cells.shape[0]):
        a, b = cells[k, 0], cells[k, 1]
        if a < room or b < room or a >= ni - room or b >= nj - room:
            return True
    return False


@kernel
def distinct(cells: np.ndarray, nj: int, stamp: np.ndarray) -> np.ndarray:
    """The distinct flat cells of ``cells`` (K, 2), in order of first sight.

    ``stamp`` (int32, one entry per cell, then a counter) marks the cells seen: each call
    counts on the counter, so nothing need be cleared, and starts afresh when it would run over.
    """
    last = stamp.shape[0] - 1
    if stamp[last] >= 2**31 - 2:
        stamp[:] = 0
    stamp[last] += 1
    mark = stamp[last]
    flat = np.empty(cells.shape[0], dtype=np.int64)
    k = 0
    for e in range(cells.shape[0]):
        f = cells[e, 0] * nj + cells[e, 1]
        if stamp[f] != mark:
            stamp[f] = mark
            flat[k] = f
            k += 1
    return flat[:k]


@kernel
def grow_disc(count: np.ndarray, disc: np.ndarray, i: int, j: int, sign: int) -> None:
    """Add ``sign`` to ``count`` over the offsets ``disc`` (K, 2) about cell ``(i, j)``."""
    ni, nj = count.shape
    for m in range(disc.shape[0]):
        a, b = i + disc[m, 0], j + disc[m, 1]
        if 0 <= a < ni and 0 <= b < nj:
            count[a, b] += sign


@kernel
def _flip(grid: GridArrays, i: int, j: int, now: bool) -> int:
    """Cell ``(i, j)`` becomes occupied (``now``) or free, its bands' counts with it; +1 or -1."""
    grid.occupied[i, j] = now
    sign = 1 if now else -1
    grow_disc(grid.inflated, grid.disc, i, j, sign)
    if grid.bands > 1:
        grow_disc(grid.inner, grid.inner_disc, i, j, sign)
        grow_disc(grid.outer, grid.outer_disc, i, j, sign)
    return sign


@kernel
def settle(grid: GridArrays, flat: np.ndarray) -> tuple[bool, int]:
    """Bring ``occupied`` and the counts up to date at the distinct flat cells ``flat``.

    Returns:
        Whether any cell changed, and the cells that became occupied less those that stopped.
    """
    evidence, occupied = grid.evidence, grid.occupied
    nj = evidence.shape[1]
    changed, net = False, 0
    for f in flat:
        i, j = f // nj, f % nj
        now = evidence[i, j] > 0
        if now != occupied[i, j]:
            changed = True
            net += _flip(grid, i, j, now)
    return changed, net


@kernel
def settle_cells(grid: GridArrays, cells: np.ndarray) -> tuple[bool, int]:
    """:func:`settle` of ``cells`` (K, 2) inside the grid, each as often as it is listed.

    Each listed cell is compared as it stood before any was settled: a cell listed twice
    whose evidence changed grows its counts twice.
    """
    evidence, occupied = grid.evidence, grid.occupied
    k = cells.shape[0]
    now = np.empty(k, dtype=np.bool_)
    was = np.empty(k, dtype=np.bool_)
    for e in range(k):
        now[e] = evidence[cells[e, 0], cells[e, 1]] > 0
        was[e] = occupied[cells[e, 0], cells[e, 1]]
    changed, net = False, 0
    for e in range(k):
        if now[e] != was[e]:
            changed = True
            net += _flip(grid, cells[e, 0], cells[e, 1], now[e])
    return changed, net
