"""Occupied grid cells merged into few axis-aligned rectangles.

Pure NumPy. Each run of occupied cells along one axis is a strip; strips with the same ends in
consecutive rows join into one rectangle. Walls in a map, one or a few cells thick, become one
rectangle each. The merge is tried along both axes and the one with fewer rectangles is kept.
"""

from __future__ import annotations

import numpy as np


def _runs(occupied: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row, first and one-past-last column of every run of True cells along axis 1."""
    padded = np.zeros((occupied.shape[0], occupied.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = occupied
    step = np.diff(padded, axis=1)
    rows, starts = np.nonzero(step == 1)
    _, ends = np.nonzero(step == -1)
    return rows, starts, ends


def _merge_rows(occupied: np.ndarray) -> np.ndarray:
    """Rectangles (K, 4) as ``i0, j0, i1, j1`` (ends exclusive), runs along axis 1."""
    rows, starts, ends = _runs(occupied)
    if rows.size == 0:
        return np.zeros((0, 4), dtype=int)
    order = np.lexsort((rows, ends, starts))
    rows, starts, ends = rows[order], starts[order], ends[order]
    new = np.ones(rows.size, dtype=bool)
    new[1:] = (starts[1:] != starts[:-1]) | (ends[1:] != ends[:-1]) | (rows[1:] != rows[:-1] + 1)
    first = np.flatnonzero(new)
    last = np.r_[first[1:], rows.size] - 1
    return np.stack([rows[first], starts[first], rows[last] + 1, ends[first]], axis=1)


def merge_cells(occupied: np.ndarray) -> np.ndarray:
    """Cover the True cells of a 2-D grid exactly with non-overlapping rectangles.

    Args:
        occupied: Cells (n0, n1), True where occupied.

    Returns:
        Rectangles (K, 4) of cell indices ``i0, j0, i1, j1``, the ends exclusive: the cells
        ``occupied[i0:i1, j0:j1]``. Sorted, so the same grid gives the same list.
    """
    grid = np.asarray(occupied, dtype=bool)
    if grid.ndim != 2:
        raise ValueError(f"occupied must be a 2-D grid, got shape {grid.shape}")
    along_rows = _merge_rows(grid)
    along_cols = _merge_rows(grid.T)[:, [1, 0, 3, 2]]
    best = along_rows if len(along_rows) <= len(along_cols) else along_cols
    return best[np.lexsort(best.T[::-1])]
