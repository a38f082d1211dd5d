"""A scan into the occupancy grid: rays carved free, their hits marked, walls guessed between.

A scan takes the cells of its three steps first, and changes nothing when one of them lies too
near the grid's edge (within :attr:`~apf_mj.nav.grid_cells.GridArrays.room`): the grid must
grow for it first, which only :class:`~apf_mj.nav.mapping.OccupancyGrid` can do (new arrays).
The steps, in order:

- carving (:func:`pass_through`): the cells a ray passes lose :data:`~apf_mj.nav.grid_cells.PASS`,
  but a cell a ray ended in keeps its evidence: the worlds are static, and a ray grazing a wall
  at a shallow angle passes through the wall's cells well before its own hit;
- marking (:func:`mark_cells`): a hit's cell gains :data:`~apf_mj.nav.grid_cells.HIT` and keeps
  the hit as its surface point;
- guessing (:func:`guess_cells`): an unknown cell (evidence 0) on a wall guessed between two
  neighbouring hits of one obstacle becomes weakly occupied (evidence 1), so the first ray that
  passes through it opens it again.

:func:`scan_into_map` does the three for one scan, in that order, in one call.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mj.nav.grid_cells import (
    HIT,
    LEAST,
    MOST,
    PASS,
    GridArrays,
    cell_at,
    cells_of,
    distinct,
    near_edge,
    settle,
)
from apf_mj.nav.jit import kernel

_NO_LABELS = np.zeros(0, dtype=np.int64)
NOISE_SEEN = (3.0, 8.0, 0.015)
"""Under range noise ``sigma``, a ray that passes within the third [m] of an occupied cell's
surface point and ends between the first and the second times ``sigma`` past it sees through
it (:func:`clear_noise`): nearer, the two returns agree within the noise; farther, the ray
grazes a wall's face to hit it again beyond."""
"""The labels :func:`scan_into_map` is given when no wall is guessed."""


def wall_labels(hits: np.ndarray, labels: np.ndarray | None) -> tuple[np.ndarray, bool]:
    """The labels a scan's walls are guessed by in the kernels, and whether any are guessed.

    Walls are guessed only where every one of two or more rays ``hits`` (N, 2) has a label;
    else the kernels are given none.
    """
    guess = labels is not None and len(labels) == len(hits) and len(hits) > 1
    return (np.ascontiguousarray(labels, dtype=np.int64) if guess else _NO_LABELS), guess


@kernel
def ray_cells(grid: GridArrays, x: float, y: float, ends: np.ndarray, short: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """The cells that rays from ``(x, y)`` to ``ends`` (K, 2) [m] pass, ray by ray.

    Each ray is sampled every 0.7 cells up to ``short`` [m] before its end; every ray must be
    longer than ``short``.

    Returns:
        The samples' cells (N, 2) and their lower and upper corner ``(x0, y0, x1, y1)`` [m].
    """
    origin_x, origin_y, resolution = grid.origin_x, grid.origin_y, grid.resolution
    step = 0.7 * resolution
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
            cells[n, 0], cells[n, 1] = cell_at(px, py, origin_x, origin_y, resolution)
            n += 1
    return cells[:n], box


@kernel
def carved_cells(grid: GridArrays, x: float, y: float, ends: np.ndarray, short: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`ray_cells` of the finite rows of ``ends`` (K, 2) [m] longer than ``short`` [m].

    Returns:
        The cells (N, 2) and the samples' corners, as :func:`ray_cells`; no cells and an
        empty box when no ray is kept.
    """
    kept = np.empty((ends.shape[0], 2))
    k = 0
    for e in range(ends.shape[0]):
        if (math.isfinite(ends[e, 0]) and math.isfinite(ends[e, 1])
                and math.hypot(ends[e, 0] - x, ends[e, 1] - y) > short):
            kept[k, 0], kept[k, 1] = ends[e, 0], ends[e, 1]
            k += 1
    if k == 0:
        return np.empty((0, 2), dtype=np.int64), np.array([math.inf, math.inf, -math.inf,
                                                           -math.inf])
    return ray_cells(grid, x, y, kept[:k], short)


@kernel
def segment_points(starts: np.ndarray, stops: np.ndarray, origin_x: float, origin_y: float,
                   resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every half cell or less along segments ``starts[k] -> stops[k]`` (K, 2) [m].

    Every segment gets as many points as the longest needs, its two ends included, segment
    by segment, (K * (steps + 1), 2) [m]; with their cells (as :func:`cell_at` of the grid at
    ``origin_x``, ``origin_y`` [m] of cells ``resolution`` [m]) from the same pass.

    Returns:
        The points and their cells.
    """
    k = starts.shape[0]
    far = 0.0
    for e in range(k):
        dx, dy = stops[e, 0] - starts[e, 0], stops[e, 1] - starts[e, 1]
        far = max(far, math.sqrt(dx * dx + dy * dy))
    steps = max(1, int(math.ceil(far / (0.5 * resolution)))) if k else 0
    points = np.empty((k * (steps + 1), 2))
    cells = np.empty((k * (steps + 1), 2), dtype=np.int64)
    g = 0
    for e in range(k):
        for s in range(steps + 1):
            t = 1.0 if s == steps else s * (1.0 / steps)
            px = starts[e, 0] + t * (stops[e, 0] - starts[e, 0])
            py = starts[e, 1] + t * (stops[e, 1] - starts[e, 1])
            points[g, 0], points[g, 1] = px, py
            cells[g, 0], cells[g, 1] = cell_at(px, py, origin_x, origin_y, resolution)
            g += 1
    return points, cells


@kernel
def wall_points(grid: GridArrays, hits: np.ndarray, labels: np.ndarray, widest: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Points on the walls guessed between neighbouring ``hits`` (N, 2) [m] of one label.

    Each hit and the next round the scan (the last and the first too) that share a label >= 0
    and lie more than a cell and at most ``widest`` [m] apart: hits less than a cell apart
    already mark the cells between them, and a gap wider than ``widest`` (the robot) is never
    guessed shut. Two hits one of which is not finite guess nothing.

    Returns:
        :func:`segment_points` of those walls (M, 2) [m], and their cells (M, 2).
    """
    resolution = grid.resolution
    m = hits.shape[0]
    starts = np.empty((m, 2))
    stops = np.empty((m, 2))
    n = 0
    for e in range(m):
        f = (e + 1) % m
        if labels[e] >= 0 and labels[e] == labels[f]:
            dx, dy = hits[f, 0] - hits[e, 0], hits[f, 1] - hits[e, 1]
            length2 = dx * dx + dy * dy
            if length2 > resolution * resolution and length2 <= widest * widest:
                starts[n, 0], starts[n, 1] = hits[e, 0], hits[e, 1]
                stops[n, 0], stops[n, 1] = hits[f, 0], hits[f, 1]
                n += 1
    return segment_points(starts[:n], stops[:n], grid.origin_x, grid.origin_y, resolution)


@kernel
def pass_through(grid: GridArrays, cells: np.ndarray) -> tuple[bool, int]:
    """Rays passed through ``cells`` (K, 2): they lose :data:`PASS`, as the module says.

    Returns:
        Whether the map changed, and the cells that became occupied less those that stopped.
    """
    evidence, nj = grid.evidence, grid.evidence.shape[1]
    flat = distinct(cells, nj, grid.seen)
    for f in flat:
        value = int(evidence[f // nj, f % nj])
        if value < HIT:
            evidence[f // nj, f % nj] = max(value - PASS, LEAST)
    return settle(grid, flat)


@kernel
def mark_cells(grid: GridArrays, cells: np.ndarray, points: np.ndarray) -> tuple[bool, int]:
    """Ray ends ``points`` (K, 2) [m] in ``cells`` (K, 2): each cell gains :data:`HIT` once.

    Each cell keeps the last of its points as its surface point.

    Returns:
        Whether the map changed, and the cells that became occupied less those that stopped.
    """
    evidence, surface, nj = grid.evidence, grid.surface, grid.evidence.shape[1]
    for e in range(cells.shape[0]):
        i, j = cells[e, 0], cells[e, 1]
        surface[i, j, 0], surface[i, j, 1] = points[e, 0], points[e, 1]
    flat = distinct(cells, nj, grid.seen)
    for f in flat:
        evidence[f // nj, f % nj] = min(max(int(evidence[f // nj, f % nj]), 0) + HIT, MOST)
    return settle(grid, flat)


@kernel
def guess_cells(grid: GridArrays, cells: np.ndarray, points: np.ndarray) -> tuple[bool, int]:
    """Points (K, 2) [m] in ``cells`` (K, 2) probably on an obstacle: unknown cells get 1.

    A cell unknown (evidence 0) before any of them keeps the last of its points as its surface
    point; cells that rays have passed through (or ended in) keep their evidence.

    Returns:
        Whether the map changed, and the cells that became occupied less those that stopped.
    """
    evidence, surface, nj = grid.evidence, grid.surface, grid.evidence.shape[1]
    k = cells.shape[0]
    unknown = np.zeros(k, dtype=np.bool_)
    for e in range(k):
        unknown[e] = evidence[cells[e, 0], cells[e, 1]] == 0
    for e in range(k):
        if unknown[e]:
            i, j = cells[e, 0], cells[e, 1]
            surface[i, j, 0], surface[i, j, 1] = points[e, 0], points[e, 1]
    flat = distinct(cells[unknown], nj, grid.seen)
    for f in flat:
        evidence[f // nj, f % nj] = 1
    return settle(grid, flat)


@kernel
def scan_into_map(grid: GridArrays, x: float, y: float, carved: np.ndarray, short: float,
                  hits: np.ndarray, labels: np.ndarray, guess: bool, widest: float,
                  sigma: float = 0.0) -> int:
    """One scan from ``(x, y)`` [m] into the map: carve, mark, and guess walls, in that order.

    The rays to ``carved`` (K, 2) [m] (some of the scan's hits, or none) are carved up to
    ``short`` [m] before their ends (:func:`carved_cells`); the finite ``hits`` (N, 2) [m] are
    marked; with ``guess``, the walls of :func:`wall_points` between them by their ``labels``
    (N,) are guessed, ``widest`` [m] apart at most (``labels`` as
    :func:`wall_labels` gives them); with a range noise ``sigma`` [m] over 0, last,
    :func:`clear_noise`.

    Returns:
        How many times the map changed (the grid's ``version`` goes up by that, once a step
        that changed it), or -1, having changed nothing, when a cell of the scan lies too near
        the grid's edge: the grid must grow first.
    """
    carve, _ = carved_cells(grid, x, y, carved, short)
    mark, mark_points = cells_of(grid, hits)
    if guess:
        wall_at, wall = wall_points(grid, hits, labels, widest)
    else:
        wall_at, wall = np.empty((0, 2)), np.empty((0, 2), dtype=np.int64)
    if near_edge(grid, carve) or near_edge(grid, mark) or near_edge(grid, wall):
        return -1
    changes = 0  # each step that changed the map, once; a step with no cells changes nothing
    if carve.shape[0]:
        changes += int(pass_through(grid, carve)[0])
    if mark.shape[0]:
        changes += int(mark_cells(grid, mark, mark_points)[0])
    if wall.shape[0]:
        changes += int(guess_cells(grid, wall, wall_at)[0])
    if sigma > 0:
        changes += int(clear_noise(grid, x, y, hits, sigma)[0])
    return changes


@kernel
def clear_seen_through(grid: GridArrays, x: float, y: float, hits: np.ndarray, beyond: float,
                       width: float, come_out: bool = False, within: float = math.inf,
                       drop: int = MOST) -> tuple[bool, int]:
    """Forget the occupied cells whose surface point a ray of this scan passed through.

    A ray from ``(x, y)`` [m] to its hit that passes within ``width`` [m] of a cell's surface
    point, and ends more than ``beyond`` [m] (and at most ``within``) past it, shows that
    nothing stands there now: the cell loses ``drop`` of its evidence, down to 0 (unknown),
    once per scan (the default, :data:`~apf_mj.nav.grid_cells.MOST`, forgets it). Carving
    (:func:`pass_through`) leaves every cell hit once (:data:`~apf_mj.nav.grid_cells.HIT`)
    occupied for good, so that grazing rays do not open walls; a ray through the very point
    that was hit does not graze it. Rays that hit nothing (NaN rows of ``hits`` (N, 2) [m])
    clear nothing.

    With ``come_out``, a ray clears such a cell only if, past it, it crosses a cell that is
    not occupied before it reaches its hit's own cell. A ray that runs along a wall's face,
    through the surface points of the face's cells, to hit the same face farther on stays
    in occupied cells to its end: it saw the face, not through it.

    Returns:
        Whether the map changed, and the cells that became occupied less those that stopped.
    """
    evidence, occupied, surface = grid.evidence, grid.occupied, grid.surface
    origin_x, origin_y, resolution = grid.origin_x, grid.origin_y, grid.resolution
    ni, nj = evidence.shape
    step = 0.7 * resolution
    cleared = np.empty((0, 2), dtype=np.int64)
    found = []
    for e in range(hits.shape[0]):
        hx, hy = hits[e, 0], hits[e, 1]
        if not (math.isfinite(hx) and math.isfinite(hy)):
            continue
        length = math.hypot(hx - x, hy - y)
        if length <= beyond:
            continue
        ux, uy = (hx - x) / length, (hy - y) / length
        last_i, last_j = cell_at(hx, hy, origin_x, origin_y, resolution)
        along, pending = 0.0, 0  # cells found that the ray has not yet come out beyond
        while along < (length if come_out else length - beyond):
            i, j = cell_at(x + ux * along, y + uy * along, origin_x, origin_y, resolution)
            along += step
            if come_out and i == last_i and j == last_j:
                break
            if not (0 <= i < ni and 0 <= j < nj and occupied[i, j]):
                pending = 0  # out in free space: what it passed through was seen through
                continue
            sx, sy = surface[i, j, 0] - x, surface[i, j, 1] - y
            ahead = sx * ux + sy * uy
            if abs(sx * uy - sy * ux) < width and length - within <= ahead < length - beyond:
                found.append((i, j))
                pending += 1
        if come_out:
            for _ in range(pending):
                found.pop()
    if found:
        cleared = np.empty((len(found), 2), dtype=np.int64)
        for k in range(len(found)):
            cleared[k, 0], cleared[k, 1] = found[k]
    flat = distinct(cleared, nj, grid.seen)
    for f in flat:
        evidence[f // nj, f % nj] = max(int(evidence[f // nj, f % nj]) - drop, 0)
    return settle(grid, flat)


@kernel
def clear_noise(grid: GridArrays, x: float, y: float, hits: np.ndarray,
                sigma: float) -> tuple[bool, int]:
    """Under range noise ``sigma`` [m], the cells of returns short by the noise open again.

    A return short by the noise marks the cell in front of a surface, and carving never opens
    a cell a ray ended in: the walls would grow a cell into the rooms. Each occupied cell whose
    surface point a ray from ``(x, y)`` [m] to its hit (``hits`` (N, 2) [m]) sees through, at
    the reaches of :data:`NOISE_SEEN`, loses :data:`~apf_mj.nav.grid_cells.PASS`
    (:func:`clear_seen_through`): a cell hit again and again stays, one a tail of the noise hit
    now and then goes.

    Returns:
        Whether the map changed, and the cells that became occupied less those that stopped.
    """
    beyond, within, width = NOISE_SEEN
    return clear_seen_through(grid, x, y, hits, beyond * sigma, width, False, within * sigma,
                              PASS)
