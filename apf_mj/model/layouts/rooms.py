"""The ``rooms`` layout: a floor cut into rooms by straight walls, the rooms joined by doors.

The floor is split recursively (a binary space partition) into rooms of 3 to 8 m a side; a
random spanning tree of doors joins every room, and a few more doors make loops.
"""

from __future__ import annotations

import numpy as np

from apf_mj.model.layouts.partition import Rect, connect, line_thicknesses, shared_edges, walls
from apf_mj.model.layouts.plan import Plan, between, snap
from apf_mj.model.layouts.spec import LayoutSpec

MIN_ROOM = 3.0
"""Smallest side of a room [m]."""

MAX_ROOM = 8.0
"""Rooms larger than this along a side are always split [m]."""


def split(rng: np.random.Generator, rect: Rect, min_side: float, max_side: float,
          stop: float = 0.3) -> list[Rect]:
    """Cut ``rect`` recursively into rectangles with sides from ``min_side`` [m].

    Args:
        rng: Random source.
        rect: The area to cut [m].
        min_side: Smallest side of a piece [m].
        max_side: A piece with a longer side is cut again [m].
        stop: Chance that a piece small enough is left whole [-].

    Returns:
        The pieces, tiling ``rect``.
    """
    x0, y0, x1, y1 = rect
    width, height = x1 - x0, y1 - y0
    can_x, can_y = width >= 2 * min_side, height >= 2 * min_side
    small = width <= max_side and height <= max_side
    if not (can_x or can_y) or (small and rng.random() < stop):
        return [rect]
    if can_x and can_y:
        along_x = width > 1.25 * height or (height <= 1.25 * width and rng.random() < 0.5)
    else:
        along_x = can_x
    if along_x:
        cut = snap(between(rng, x0 + min_side, x1 - min_side))
        halves = [(x0, y0, cut, y1), (cut, y0, x1, y1)]
    else:
        cut = snap(between(rng, y0 + min_side, y1 - min_side))
        halves = [(x0, y0, x1, cut), (x0, cut, x1, y1)]
    return [piece for half in halves for piece in split(rng, half, min_side, max_side, stop)]


def centres(spaces: list[Rect]) -> np.ndarray:
    """Centres of the spaces (N, 2) [m]."""
    return np.array([(0.5 * (x0 + x1), 0.5 * (y0 + y1)) for x0, y0, x1, y1 in spaces]).round(3)


def draw(rng: np.random.Generator, spec: LayoutSpec) -> Plan:
    """Draw a ``rooms`` layout."""
    rooms = split(rng, spec.bounds, MIN_ROOM, MAX_ROOM)
    thickness = line_thicknesses(rng, rooms, spec.bounds, spec.wall_thickness,
                                 spec.outer_thickness)
    edges = shared_edges(rooms)
    doors = connect(rng, rooms, list(range(len(rooms))), edges, thickness, spec.door_width,
                    extra=0.2)
    blocks = walls(rooms, spec.bounds, set(), doors, thickness)
    return Plan(tuple(blocks), (), tuple(doors), centres(rooms))
