"""Floors tiled with rectangular spaces (rooms, corridor pieces, maze cells) and the walls between.

A wall stands on every boundary between two spaces, and along the outer edge, centred on the
boundary line, except between spaces that are *open* to each other (corridor pieces, maze
passages). Collinear boundaries merge into one wall box; a door cuts a gap of its exact width.
Each line has one thickness. Wall ends reach over the crossing line by half its thickness, so
corners and T-junctions close; the ends at a door do not, so the door keeps its width.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from apf_mj.model.layouts.plan import Block, Door, snap

Rect = tuple[float, float, float, float]
"""A space: ``x0, y0, x1, y1`` [m]."""

Line = tuple[bool, float]
"""A boundary line: (vertical, coordinate); vertical lines are ``x = coordinate`` [m]."""

EPS = 1e-6
DOOR_MARGIN = 0.3
"""Least distance from a door's edge to the end of the boundary it is in [m]."""


@dataclass(frozen=True)
class Edge:
    """The boundary two spaces share.

    Attributes:
        vertical: Whether it runs along y.
        line: Its x (vertical) or y (horizontal) [m].
        lo: Its lower end along the line [m].
        hi: Its upper end along the line [m].
    """

    vertical: bool
    line: float
    lo: float
    hi: float

    @property
    def length(self) -> float:
        """Length [m]."""
        return self.hi - self.lo


def _key(value: float) -> float:
    return round(value, 4)


def shared_edges(spaces: list[Rect]) -> dict[tuple[int, int], Edge]:
    """Every pair of spaces ``(i, j)``, i < j, that share a boundary of positive length."""
    by_x0: dict[float, list[int]] = defaultdict(list)
    by_y0: dict[float, list[int]] = defaultdict(list)
    for i, (x0, y0, _, _) in enumerate(spaces):
        by_x0[_key(x0)].append(i)
        by_y0[_key(y0)].append(i)
    edges = {}
    for i, (x0, y0, x1, y1) in enumerate(spaces):
        for j in by_x0.get(_key(x1), []):
            lo, hi = max(y0, spaces[j][1]), min(y1, spaces[j][3])
            if hi - lo > EPS:
                edges[min(i, j), max(i, j)] = Edge(True, x1, lo, hi)
        for j in by_y0.get(_key(y1), []):
            lo, hi = max(x0, spaces[j][0]), min(x1, spaces[j][2])
            if hi - lo > EPS:
                edges[min(i, j), max(i, j)] = Edge(False, y1, lo, hi)
    return edges


def line_thicknesses(rng: np.random.Generator, spaces: list[Rect], bounds: Rect,
                     interior: tuple[float, float], outer: float) -> dict[Line, float]:
    """A thickness for every boundary line: drawn from ``interior`` [m], ``outer`` at the edge."""
    lines = sorted({(True, _key(s[k])) for s in spaces for k in (0, 2)}
                   | {(False, _key(s[k])) for s in spaces for k in (1, 3)})
    edge = {(True, _key(bounds[0])), (True, _key(bounds[2])),
            (False, _key(bounds[1])), (False, _key(bounds[3]))}
    return {line: outer if line in edge else round(float(rng.uniform(*interior)), 2)
            for line in lines}


def edge_thickness(thickness: Mapping[Line, float], edge: Edge) -> float:
    """Thickness of the line ``edge`` lies on [m]."""
    return thickness[edge.vertical, _key(edge.line)]


def place_door(rng: np.random.Generator, edge: Edge, width_range: tuple[float, float],
               thickness: float) -> Door | None:
    """A door of a width drawn from ``width_range`` [m] in ``edge``, or None if it cannot fit."""
    room = edge.length - 2 * DOOR_MARGIN
    if room < width_range[0] - EPS:
        return None
    widest = max(width_range[0], min(width_range[1], room))
    width = round(float(rng.uniform(width_range[0], widest)), 2)
    low, high = edge.lo + DOOR_MARGIN + 0.5 * width, edge.hi - DOOR_MARGIN - 0.5 * width
    centre = snap(float(rng.uniform(low, high)), 0.01) if high > low else 0.5 * (low + high)
    return Door(edge.vertical, edge.line, round(centre, 3), width, thickness)


def _merge(intervals: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
    merged: list[list[float]] = []
    for lo, hi in sorted(intervals):
        if merged and lo <= merged[-1][1] + EPS:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    return [(lo, hi) for lo, hi in merged]


def walls(spaces: list[Rect], bounds: Rect, open_pairs: set[tuple[int, int]],
          doors: Iterable[Door], thickness: Mapping[Line, float]) -> list[Block]:
    """The wall blocks of a tiled floor.

    Args:
        spaces: Rectangles that tile ``bounds`` exactly.
        bounds: The floor inside the outer walls' centre lines [m].
        open_pairs: Pairs ``(i, j)``, i < j, with no wall between them.
        doors: Gaps to cut, each inside one shared boundary.
        thickness: Thickness of each boundary line [m].

    Returns:
        The walls, sorted by line.
    """
    segments: dict[Line, list[tuple[float, float]]] = defaultdict(list)
    for pair, edge in shared_edges(spaces).items():
        if pair not in open_pairs:
            segments[edge.vertical, _key(edge.line)].append((edge.lo, edge.hi))
    bx0, by0, bx1, by1 = bounds
    for x0, y0, x1, y1 in spaces:
        if abs(x0 - bx0) < EPS:
            segments[True, _key(bx0)].append((y0, y1))
        if abs(x1 - bx1) < EPS:
            segments[True, _key(bx1)].append((y0, y1))
        if abs(y0 - by0) < EPS:
            segments[False, _key(by0)].append((x0, x1))
        if abs(y1 - by1) < EPS:
            segments[False, _key(by1)].append((x0, x1))
    gaps: dict[Line, list[tuple[float, float]]] = defaultdict(list)
    for door in doors:
        half = 0.5 * door.width
        gaps[door.vertical, _key(door.line)].append((door.centre - half, door.centre + half))
    blocks = []
    for (vertical, line), intervals in sorted(segments.items()):
        half = 0.5 * thickness[vertical, line]
        for lo, hi in _merge(intervals):
            pieces = [(lo, hi, True, True)]
            inside = [g for g in gaps.get((vertical, line), []) if lo - EPS <= g[0] < hi]
            for g_lo, g_hi in sorted(inside):
                a, b, a_end, _ = pieces.pop()
                pieces += [(a, g_lo, a_end, False), (g_hi, b, False, True)]
            for a, b, a_end, b_end in pieces:
                if b - a <= EPS:
                    continue
                a -= 0.5 * thickness.get((not vertical, _key(a)), 0.0) if a_end else 0.0
                b += 0.5 * thickness.get((not vertical, _key(b)), 0.0) if b_end else 0.0
                if vertical:
                    blocks.append(Block("wall", round(line - half, 4), round(a, 4),
                                        round(line + half, 4), round(b, 4)))
                else:
                    blocks.append(Block("wall", round(a, 4), round(line - half, 4),
                                        round(b, 4), round(line + half, 4)))
    return blocks


def connect(rng: np.random.Generator, spaces: list[Rect], candidates: list[int],
            edges: Mapping[tuple[int, int], Edge], thickness: Mapping[Line, float],
            width_range: tuple[float, float], extra: float,
            joined: Iterable[int] = ()) -> list[Door]:
    """Doors that join ``candidates`` into one connected set: a random spanning tree, then loops.

    Args:
        rng: Random source.
        spaces: All spaces.
        candidates: Indices of the spaces to join.
        edges: Shared boundaries (from :func:`shared_edges`).
        thickness: Thickness of each line [m].
        width_range: Door widths to draw from [m].
        extra: Chance of a door in each boundary the tree leaves shut [-].
        joined: Candidates already connected to each other another way.

    Returns:
        The doors; spaces whose boundaries are all too short for a door stay shut.
    """
    chosen = set(candidates)
    pairs = [p for p in sorted(edges) if p[0] in chosen and p[1] in chosen]
    order = rng.permutation(len(pairs))
    parent = {i: i for i in chosen}

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    together = list(joined)
    for i in together[1:]:
        parent[root(i)] = root(together[0])

    doors = []
    for k in order:
        i, j = pairs[k]
        edge = edges[i, j]
        joins = root(i) != root(j)
        if not joins and rng.random() >= extra:
            continue
        door = place_door(rng, edge, width_range, edge_thickness(thickness, edge))
        if door is not None:
            doors.append(door)
            parent[root(i)] = root(j)
    return doors
