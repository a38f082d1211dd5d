"""What an indoor layout draws: blocks, round columns, doors and candidate start/goal points.

Pure Python and NumPy, in world coordinates [m]; :mod:`apf_mj.model.indoor` turns a plan into
obstacles and MJCF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRID = 0.05
"""Layout coordinates are snapped to this grid [m], so files read well and seeds replay."""


def snap(value: float, step: float = GRID) -> float:
    """``value`` [m] rounded to a multiple of ``step`` [m], without float noise."""
    return round(round(value / step) * step, 6)


def between(rng: np.random.Generator, low: float, high: float) -> float:
    """A uniform draw from ``low`` to ``high``, or ``low`` when rounding left ``high`` below it."""
    return float(rng.uniform(low, max(low, high)))


@dataclass(frozen=True)
class Block:
    """An axis-aligned box standing on the floor.

    Attributes:
        kind: What it is: ``wall``, ``screen``, ``counter``, ``island`` or ``pillar``.
        x0: Lower x edge [m].
        y0: Lower y edge [m].
        x1: Upper x edge [m].
        y1: Upper y edge [m].
    """

    kind: str
    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def thickness(self) -> float:
        """The smaller side of the footprint [m]."""
        return min(self.x1 - self.x0, self.y1 - self.y0)


@dataclass(frozen=True)
class Column:
    """A round pillar standing on the floor.

    Attributes:
        x: Centre x [m].
        y: Centre y [m].
        radius: Radius [m].
    """

    x: float
    y: float
    radius: float


@dataclass(frozen=True)
class Door:
    """A gap in a straight wall, its full clear width free of any block.

    Attributes:
        vertical: True for a gap in a wall along y (the wall's line is ``x = line``).
        line: The wall's centre line: x of a vertical wall, y of a horizontal one [m].
        centre: The gap's centre along the wall [m].
        width: Clear width of the gap [m].
        thickness: Thickness of the wall it is in [m].
    """

    vertical: bool
    line: float
    centre: float
    width: float
    thickness: float


@dataclass(frozen=True)
class Plan:
    """One drawn layout.

    Attributes:
        blocks: Walls and furniture as boxes.
        columns: Round pillars.
        doors: The doors in the walls.
        anchors: Candidate start and goal points (N, 2), e.g. room centres [m].
    """

    blocks: tuple[Block, ...]
    columns: tuple[Column, ...]
    doors: tuple[Door, ...]
    anchors: np.ndarray
