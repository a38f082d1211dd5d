"""The cost of unknown space on escape's map, learned from what the robot has seen.

A plan crosses unknown space as if it were free: the optimistic assumption that lets it reach
a goal nobody has seen. But a world whose seen part is mostly walls will close much of what is
unknown too, and a plan that runs through the unknown at the cost of the open leads into dead
ends that a known way round would have avoided. So unknown space costs ``1 + weight * share``
times the open (:func:`unknown_cost`): ``share`` is the fraction of the cells seen (hit or
carved) that turned out occupied. It stays optimistic: unknown space is never closed, only
dearer, and never by more than ``weight``.

A new cost changes the speed of every unknown cell, and the march then starts from nothing
(it takes over only what the changes leave standing, :mod:`apf_mj.nav.marching`). So the cost
keeps to levels :data:`STEP` apart, and it leaves the one it is on only once the share's cost
lies more than :data:`HOLD` beyond the midpoint to the next: the share wanders by a few
hundredths as the robot sees more, and that moves no level.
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
STEP = 0.5
"""The levels of the cost of unknown space lie this far apart [-]: each step marches anew."""
HOLD = 0.25
"""How far beyond the midpoint to the next level the share's cost must lie to move to it [-]."""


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


def unknown_cost(grid: GridArrays, weight: float, last: float | None = None) -> float:
    """How many times the open unknown space costs: ``1 + weight * share`` on a level [-].

    The levels are ``1 + k * STEP``. With no ``last`` level, the nearest to the share's cost;
    else ``last`` itself while the share's cost lies within ``STEP / 2 + HOLD`` of it.

    Args:
        grid: The map.
        weight: The cost of unknown space where every cell seen was occupied, less 1 [-];
            0 takes unknown space as open.
        last: The level of the last plan [-], None for the first.
    """
    if not weight > 0:
        return 1.0
    raw = 1.0 + weight * seen_share(grid)
    if last is not None and abs(raw - last) <= 0.5 * STEP + HOLD:
        return last
    return 1.0 + STEP * math.floor((raw - 1.0) / STEP + 0.5)
