"""The cost of unknown space on escape's map, learned from what the robot has seen.

A plan crosses unknown space as if it were free: the optimistic assumption that lets it reach
a goal nobody has seen. But a world whose seen part is mostly walls will close much of what is
unknown too, and a plan that runs through the unknown at the cost of the open leads into dead
ends that a known way round would have avoided. So unknown space costs ``1 + weight * share``
times the open (:func:`unknown_cost`): ``share`` is the fraction of the cells seen (hit or
carved) that turned out occupied, rounded to :data:`STEP` so that the travel speeds change
seldom (a march takes over what they leave standing, :mod:`apf_mj.nav.marching`). It stays
optimistic: unknown space is never closed, only dearer, and never by more than ``weight``.
Between sparse rays the carved cells are lines; "unknown" is therefore judged by patches of
:data:`PATCH` cells a side, fixed in the plane: a patch with any cell seen is known.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mj.nav.grid_cells import GridArrays
from apf_mj.nav.jit import kernel

PATCH = 5
"""Cells a side of the square patches that are known (any cell seen) or unknown (none)."""
STEP = 0.05
"""The cost of unknown space is rounded to this [-]: each step marches the grid anew."""


@kernel
def seen_share(grid: GridArrays) -> float:
    """The fraction of the cells seen (evidence not 0) that are occupied [-]; 0 if none seen."""
    evidence = grid.evidence.ravel()
    seen = occupied = 0
    for k in range(evidence.shape[0]):
        seen += evidence[k] != 0
        occupied += evidence[k] > 0
    return occupied / seen if seen else 0.0


@kernel
def _patch_of(k: int, offset: int) -> int:
    """The patch along one axis of cell ``k`` of a grid whose cell 0 is ``offset`` in the plane."""
    return (k + offset) // PATCH - offset // PATCH


@kernel
def slow_unknown(grid: GridArrays, speed: np.ndarray, cost: float) -> int:
    """Divide in place the ``speed`` (ni, nj) of the cells in unknown patches by ``cost``.

    Returns:
        How many cells were slowed.
    """
    evidence = grid.evidence
    ni, nj = evidence.shape
    oi = int(round(grid.origin_x / grid.resolution))
    oj = int(round(grid.origin_y / grid.resolution))
    known = np.zeros((_patch_of(ni - 1, oi) + 1, _patch_of(nj - 1, oj) + 1), dtype=np.bool_)
    for i in range(ni):
        pi = _patch_of(i, oi)
        for j in range(nj):
            if evidence[i, j] != 0:
                known[pi, _patch_of(j, oj)] = True
    slowed = 0
    for i in range(ni):
        pi = _patch_of(i, oi)
        for j in range(nj):
            if not known[pi, _patch_of(j, oj)]:
                speed[i, j] /= cost
                slowed += 1
    return slowed


def unknown_cost(grid: GridArrays, weight: float) -> float:
    """How many times the open unknown space costs: ``1 + weight * share``, to :data:`STEP` [-].

    Args:
        grid: The map.
        weight: The cost of unknown space where every cell seen was occupied, less 1 [-];
            0 takes unknown space as open.
    """
    if not weight > 0:
        return 1.0
    return 1.0 + STEP * math.floor(weight * seen_share(grid) / STEP + 0.5)
