"""What escape's map forgets among movers when it shows no way: the small blobs of cells.

A person who stood for a while before the tracker knew them to move leaves cells in the map
that only a ray through their very surface points clears (``map_clear``). With 36 rays that
may never happen, and a door a person stood in stays shut. When the map shows no way to the
goal, or a robot boxed in has waited, among movers, escape forgets every blob of occupied
cells (8-connected) small enough to be a person: no wall is that small, and a post or a
table leg forgotten is seen and mapped again as the robot comes near.

A person seen beside a door's jamb, or two people side by side, are one segment with the
jamb or a wall, too long for the tracker, and their cells join the jamb's into a blob that is
not small. So escape also remembers where the tracker reported movers, and forgets with the
blobs every occupied cell that lies within a mover's radius of such a place
(:func:`visited_cells`, ``map_visited``): people walk through the same doors again and again.
A wall's cell forgotten there is mapped again by the next ray that hits it.
"""

from __future__ import annotations

import numpy as np

from apf_mj.nav.jit import kernel

BLOB_SIZE = 0.6
"""A blob forgotten fits in a square this wide [m]: a person of 0.25 m radius, and a cell of
slack on each side."""

VISIT_STEP = 0.1
"""Places where movers were reported are kept one per square this wide [m]."""

VISIT_REACH = 0.4
"""The most a place reaches, whatever the mover's radius [m]: a person's 0.25 m and the
tracker's error of its centre; a wall a person walks along keeps most of its cells."""

BLOB_PERIOD = 2.0
"""Least time between two forgettings [s]: a map that shows no way asks at every update."""


@kernel
def small_blobs(occupied: np.ndarray, most: int) -> np.ndarray:
    """The cells (K, 2) of the 8-connected blobs of ``occupied`` (ni, nj) at most ``most`` wide.

    A blob is kept where its cells span at most ``most`` cells along each axis. The blobs come
    in the row-major order of their first cells, each blob's cells in the order a depth-first
    walk from there finds them, each cell once.
    """
    ni, nj = occupied.shape
    seen = np.zeros((ni, nj), dtype=np.bool_)
    stack = np.empty((ni * nj, 2), dtype=np.int64)
    found = np.empty((ni * nj, 2), dtype=np.int64)
    kept = 0
    if most < 1:
        return found[:0]
    for i0 in range(ni):
        for j0 in range(nj):
            if not occupied[i0, j0] or seen[i0, j0]:
                continue
            seen[i0, j0] = True
            stack[0, 0], stack[0, 1] = i0, j0
            first = kept
            found[kept, 0], found[kept, 1] = i0, j0
            kept, top = kept + 1, 1
            lo_i, hi_i, lo_j, hi_j = i0, i0, j0, j0
            while top > 0:  # depth first; each cell taken into the blob as it is found
                top -= 1
                i, j = stack[top, 0], stack[top, 1]
                for di in range(-1, 2):
                    for dj in range(-1, 2):
                        a, b = i + di, j + dj
                        if 0 <= a < ni and 0 <= b < nj and occupied[a, b] and not seen[a, b]:
                            seen[a, b] = True
                            stack[top, 0], stack[top, 1] = a, b
                            found[kept, 0], found[kept, 1] = a, b
                            top, kept = top + 1, kept + 1
                            lo_i, hi_i = min(lo_i, a), max(hi_i, a)
                            lo_j, hi_j = min(lo_j, b), max(hi_j, b)
            if hi_i - lo_i + 1 > most or hi_j - lo_j + 1 > most:
                kept = first  # too wide: not a person's
    return found[:kept].copy()


@kernel
def visited_cells(occupied: np.ndarray, surface: np.ndarray, origin_x: float, origin_y: float,
                  resolution: float, places: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """The occupied cells (K, 2) whose surface point lies within ``reach`` of a place.

    Args:
        occupied: Which cells are occupied (ni, nj).
        surface: Each cell's surface point (ni, nj, 2) [m].
        origin_x: The grid's lower x [m].
        origin_y: The grid's lower y [m].
        resolution: The side of a cell [m].
        places: Where movers were reported (P, 2) [m].
        reach: How far from each place its cells lie (P,) [m].

    Returns:
        Each cell once, in row-major order.
    """
    ni, nj = occupied.shape
    near = np.zeros((ni, nj), dtype=np.bool_)
    for k in range(places.shape[0]):
        px, py, r = places[k, 0], places[k, 1], reach[k]
        i0 = max(int(np.floor((px - r - origin_x) / resolution)), 0)
        i1 = min(int(np.floor((px + r - origin_x) / resolution)) + 1, ni)
        j0 = max(int(np.floor((py - r - origin_y) / resolution)), 0)
        j1 = min(int(np.floor((py + r - origin_y) / resolution)) + 1, nj)
        for i in range(i0, i1):
            for j in range(j0, j1):
                if occupied[i, j] and not near[i, j]:
                    dx, dy = surface[i, j, 0] - px, surface[i, j, 1] - py
                    near[i, j] = dx * dx + dy * dy <= r * r
    count = 0
    for i in range(ni):
        for j in range(nj):
            count += near[i, j]
    cells = np.empty((count, 2), dtype=np.int64)
    count = 0
    for i in range(ni):
        for j in range(nj):
            if near[i, j]:
                cells[count, 0], cells[count, 1] = i, j
                count += 1
    return cells
