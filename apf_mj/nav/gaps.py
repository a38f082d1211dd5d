"""The middle of a gap on the way: where ``escape`` aims through a constriction.

The way down the navigation function runs on cell centres, so through a gap less than two
cells wider than the robot it can run up to half a cell off the gap's middle, and a robot
steered at those centres passes the gap with a jamb a few millimetres from its side, where the
safety layer stops it. :func:`tightest_gap` finds the tightest place on the way where mapped
surfaces lie within a reach on both sides across it, and the middle of the two nearest:
the midpoint, across the way, of the nearest surface point on either side.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mj.nav.grid_cells import GridArrays, cell_window
from apf_mj.nav.jit import kernel


def gap_reach(centre: int, radius: float, resolution: float, rectangle: bool) -> float:
    """How near surfaces on both sides of the way make a gap to centre on [m]; 0 for none.

    The robot's ``radius`` [m] and 1.5 cells of ``resolution`` [m]: a way half a cell off the
    middle of a gap two cells wider than the robot has the far side this far. None unless
    ``centre`` (``EscapeParams.centre_gaps``), and none for a ``rectangle``: on the tuning mazes
    and offices the Jackal gained no run from it.
    """
    return float(radius + 1.5 * resolution) if centre and not rectangle else 0.0


@kernel
def _bound(ox: float, oy: float, dx: float, dy: float, band: float, left: float, right: float
           ) -> tuple[float, float]:
    """The nearest surface across the way on its left and right, with the point ``(ox, oy)``.

    ``(ox, oy)`` [m] from the way's point, ``(dx, dy)`` the way's unit direction there; a
    point more than ``band`` [m] along the way from it does not count.
    """
    if abs(ox * dx + oy * dy) > band:
        return left, right
    across = dx * oy - dy * ox  # > 0 on the left of the way
    if across > 0:
        return min(left, across), right
    return left, min(right, -across)


@kernel
def tightest_gap(grid: GridArrays, points: np.ndarray, upto: int, reach: float,
                 hits: np.ndarray) -> tuple[int, float, float]:
    """The tightest gap on the way ``points`` (K, 2) [m] up to its point ``upto``, and its middle.

    At each point of the way, the way's direction is the line from the point before to the
    point after (the point itself at an end). The surfaces seen (``grid.surface``, a point per
    occupied cell, anywhere on the cell's stretch of wall) and this scan's ``hits`` (N, 2) [m]
    (NaN rows for none: exact where a ray grazed a jamb) that lie within a cell of the point
    along that direction are split by the side of the way they lie on; the nearest across it
    on each side bound the gap there, if both lie within ``reach`` [m] of the way. Of the gaps
    found, the narrowest is taken (the first of equals), and its middle is the way's point
    moved across the way to the midpoint of its two bounds.

    Returns:
        The index of the gap's point on the way, -1 for none (then the rest is NaN), and its
        middle (x, y) [m].
    """
    surface, occupied, resolution = grid.surface, grid.occupied, grid.resolution
    k = points.shape[0]
    best, at, mx, my = math.inf, -1, math.nan, math.nan
    for e in range(min(upto + 1, k)):
        a, b = max(e - 1, 0), min(e + 1, k - 1)
        dx, dy = points[b, 0] - points[a, 0], points[b, 1] - points[a, 1]
        length = math.hypot(dx, dy)
        if length < 1e-9:
            continue
        dx, dy = dx / length, dy / length
        px, py = points[e, 0], points[e, 1]
        left, right = math.inf, math.inf  # the nearest surface across the way on each side
        lo_i, hi_i, lo_j, hi_j = cell_window(grid, px, py, reach + resolution)
        for i in range(lo_i, hi_i):
            for j in range(lo_j, hi_j):
                if occupied[i, j]:
                    left, right = _bound(surface[i, j, 0] - px, surface[i, j, 1] - py, dx, dy,
                                         resolution, left, right)
        for h in range(hits.shape[0]):
            if math.isfinite(hits[h, 0]) and math.isfinite(hits[h, 1]):
                left, right = _bound(hits[h, 0] - px, hits[h, 1] - py, dx, dy, resolution,
                                     left, right)
        if left <= reach and right <= reach and left + right < best:
            best, at = left + right, e
            middle = 0.5 * (left - right)
            mx, my = px - dy * middle, py + dx * middle
    return at, mx, my
