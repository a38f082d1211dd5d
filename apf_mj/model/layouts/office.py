"""The ``office`` layout: corridors with rooms off both sides, and dead ends.

A spine corridor crosses the floor, reaching the outer wall or stopping at an end room. On
larger floors branch corridors leave it up, down or both, each ending at the outer wall or short
of it: dead ends. The rest of the floor is cut into offices; each office next to a corridor has
a door onto it, the others a door into an office that leads there. Corridors are 1.4-2.4 m wide.
"""

from __future__ import annotations

import numpy as np

from apf_mj.model.layouts.partition import (
    Rect,
    connect,
    edge_thickness,
    line_thicknesses,
    place_door,
    shared_edges,
    walls,
)
from apf_mj.model.layouts.plan import Plan, between, snap
from apf_mj.model.layouts.rooms import centres, split
from apf_mj.model.layouts.spec import LayoutSpec
from apf_mj.model.rectangles import merge_cells

BRANCH_SPACING = 11.0
"""Floor width per branch corridor [m]."""


def _end(rng: np.random.Generator, spare: float) -> float:
    """How far a corridor stops short of the outer wall [m].

    Either 0 (it meets the wall) or room for an end room of 3-5 m, when ``spare`` [m] allows.
    """
    if spare < 3.0 or rng.random() < 0.5:
        return 0.0
    return snap(between(rng, 3.0, min(5.0, spare)))


def _corridors(rng: np.random.Generator, spec: LayoutSpec) -> list[Rect]:
    x0, y0, x1, y1 = spec.bounds
    width = snap(float(rng.uniform(1.6, 2.4)))
    low = snap(between(rng, y0 + 0.35 * spec.height, y1 - 0.35 * spec.height - width))
    spine = (x0 + _end(rng, 0.25 * spec.width), low, x1 - _end(rng, 0.25 * spec.width),
             low + width)
    corridors = [spine]
    count = int((spine[2] - spine[0]) // BRANCH_SPACING)
    slot = (spine[2] - spine[0]) / max(count, 1)
    for k in range(count):
        branch = snap(float(rng.uniform(1.4, 2.0)))
        left = snap(between(rng, spine[0] + k * slot + 3.0,
                            spine[0] + (k + 1) * slot - 3.0 - branch))
        way = rng.choice(3)
        if way in (0, 2):
            corridors.append((left, spine[3], left + branch, y1 - _end(rng, y1 - spine[3] - 4.0)))
        if way in (1, 2):
            corridors.append((left, y0 + _end(rng, spine[1] - y0 - 4.0), left + branch, spine[1]))
    return corridors


def _tiles(bounds: Rect, corridors: list[Rect]) -> tuple[list[Rect], list[Rect]]:
    """The floor cut along every corridor edge: corridor pieces and the blocks between them."""
    xs = sorted({bounds[0], bounds[2], *(c[k] for c in corridors for k in (0, 2))})
    ys = sorted({bounds[1], bounds[3], *(c[k] for c in corridors for k in (1, 3))})
    cx = 0.5 * (np.array(xs[:-1]) + np.array(xs[1:]))
    cy = 0.5 * (np.array(ys[:-1]) + np.array(ys[1:]))
    inside = np.zeros((len(cx), len(cy)), dtype=bool)
    for c in corridors:
        inside |= np.outer((cx > c[0]) & (cx < c[2]), (cy > c[1]) & (cy < c[3]))

    def rects(mask: np.ndarray) -> list[Rect]:
        return [(xs[i0], ys[j0], xs[i1], ys[j1]) for i0, j0, i1, j1 in merge_cells(mask)]

    return rects(inside), rects(~inside)


def draw(rng: np.random.Generator, spec: LayoutSpec) -> Plan:
    """Draw an ``office`` layout."""
    halls, blocks = _tiles(spec.bounds, _corridors(rng, spec))
    offices = [room for block in blocks for room in split(rng, block, 3.0, 6.0, stop=0.5)]
    spaces = halls + offices
    thickness = line_thicknesses(rng, spaces, spec.bounds, spec.wall_thickness,
                                 spec.outer_thickness)
    edges = shared_edges(spaces)
    corridor = set(range(len(halls)))
    open_pairs = {p for p in edges if p[0] in corridor and p[1] in corridor}
    doors, reached = [], set(corridor)
    for room in range(len(halls), len(spaces)):
        fronts = [(edges[p].length, p) for p in edges if room in p and (set(p) & corridor)]
        for _, pair in sorted(fronts, reverse=True):
            edge = edges[pair]
            door = place_door(rng, edge, spec.door_width, edge_thickness(thickness, edge))
            if door is not None:
                doors.append(door)
                reached.add(room)
                break
    # Offices with no corridor door are joined through the offices next to them.
    doors += connect(rng, spaces, list(range(len(halls), len(spaces))), edges, thickness,
                     spec.door_width, extra=0.0, joined=sorted(reached - corridor))
    blocks_out = walls(spaces, spec.bounds, open_pairs, doors, thickness)
    return Plan(tuple(blocks_out), (), tuple(doors), centres(spaces))
