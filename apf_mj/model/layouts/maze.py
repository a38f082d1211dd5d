"""The ``maze`` layout: a grid maze with corridors 1-2 m wide, dead ends and a few loops.

A depth-first walk over the grid of cells opens a passage into every cell (a perfect maze, full
of dead ends); a few more walls are then removed, so that a wrong turn is not always a dead end.
Every wall line has its own thickness, 0.1-0.2 m; a corridor's clear width is the cell pitch less
the wall, 1.0-2.0 m.
"""

from __future__ import annotations

import numpy as np

from apf_mj.model.layouts.partition import Rect, line_thicknesses, walls
from apf_mj.model.layouts.plan import Plan
from apf_mj.model.layouts.rooms import centres
from apf_mj.model.layouts.spec import LayoutSpec

WALL = (0.1, 0.2)
"""Range of the maze walls' thickness [m]."""

CLEAR_WIDTH = (1.0, 2.0)
"""Range of the corridors' clear width [m]."""

LOOPS = 0.08
"""Chance that a wall the walk left standing is removed [-]."""


def _pitch(rng: np.random.Generator, span: float, outer: float) -> int:
    """How many cells fit along ``span`` [m] for a clear width drawn in range."""
    target = float(rng.uniform(CLEAR_WIDTH[0] + 0.15, CLEAR_WIDTH[1] - 0.1)) + WALL[1]
    cells = max(2, round(span / target))
    widest = max(WALL[1], 0.5 * (outer + WALL[1]))
    while span / cells - widest < CLEAR_WIDTH[0] and cells > 2:
        cells -= 1
    while span / cells - WALL[0] > CLEAR_WIDTH[1]:
        cells += 1
    return cells


def draw(rng: np.random.Generator, spec: LayoutSpec) -> Plan:
    """Draw a ``maze`` layout."""
    x0, y0, x1, y1 = spec.bounds
    nx = _pitch(rng, spec.width, spec.outer_thickness)
    ny = max(2, round(spec.height / (spec.width / nx)))
    xs, ys = np.linspace(x0, x1, nx + 1).round(4), np.linspace(y0, y1, ny + 1).round(4)
    cells: list[Rect] = [(float(xs[i]), float(ys[j]), float(xs[i + 1]), float(ys[j + 1]))
                         for i in range(nx) for j in range(ny)]
    index = lambda i, j: i * ny + j  # noqa: E731
    opened: set[tuple[int, int]] = set()
    seen = np.zeros((nx, ny), dtype=bool)
    first = (int(rng.integers(nx)), int(rng.integers(ny)))
    seen[first] = True
    stack = [first]
    while stack:
        i, j = stack[-1]
        steps = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                 if 0 <= i + di < nx and 0 <= j + dj < ny and not seen[i + di, j + dj]]
        if not steps:
            stack.pop()
            continue
        nxt = steps[int(rng.integers(len(steps)))]
        seen[nxt] = True
        a, b = index(i, j), index(*nxt)
        opened.add((min(a, b), max(a, b)))
        stack.append(nxt)
    for i in range(nx):
        for j in range(ny):
            for ni, nj in ((i + 1, j), (i, j + 1)):
                if ni < nx and nj < ny and rng.random() < LOOPS:
                    opened.add((index(i, j), index(ni, nj)))
    thickness = line_thicknesses(rng, cells, spec.bounds, WALL, spec.outer_thickness)
    blocks = walls(cells, spec.bounds, opened, (), thickness)
    return Plan(tuple(blocks), (), (), centres(cells))
