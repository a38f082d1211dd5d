"""The ``hall`` layout: one open hall with a grid of pillars, counters, islands and screens.

Pillars (round or square) stand on a regular grid with a few left out. Counters (some L-shaped),
islands and thin free-standing screens (0.1-0.2 m) are then scattered with aisles of at least
``AISLE`` between any two pieces and between a piece and a wall, until they cover about a
tenth of the floor.
"""

from __future__ import annotations

import numpy as np

from apf_mj.model.layouts.partition import line_thicknesses, walls
from apf_mj.model.layouts.plan import Block, Column, Plan, between, snap
from apf_mj.model.layouts.spec import LayoutSpec

AISLE = 1.2
"""Least free gap between two pieces of furniture, or a piece and a wall [m]."""

COVER = 0.1
"""Fraction of the floor the furniture aims to cover [-]."""


def _pillars(rng: np.random.Generator, inner: tuple[float, float, float, float]
             ) -> tuple[list[Block], list[Column]]:
    x0, y0, x1, y1 = inner
    round_pillars = rng.random() < 0.5
    half = snap(float(rng.uniform(0.15, 0.3)))
    pitch_x, pitch_y = (snap(float(v)) for v in rng.uniform(4.0, 7.0, 2))
    xs = np.arange(x0 + 2.0 + 0.5 * ((x1 - x0 - 4.0) % pitch_x), x1 - 2.0 + 1e-6, pitch_x)
    ys = np.arange(y0 + 2.0 + 0.5 * ((y1 - y0 - 4.0) % pitch_y), y1 - 2.0 + 1e-6, pitch_y)
    blocks, columns = [], []
    for x in xs:
        for y in ys:
            if rng.random() < 0.15:
                continue
            x, y = snap(float(x)), snap(float(y))
            if round_pillars:
                columns.append(Column(x, y, half))
            else:
                blocks.append(Block("pillar", x - half, y - half, x + half, y + half))
    return blocks, columns


def _piece(rng: np.random.Generator, inner: tuple[float, float, float, float]) -> list[Block]:
    """One piece of furniture, possibly of two boxes, at a random place."""
    kind = ("counter", "island", "screen")[int(rng.choice(3, p=[0.4, 0.25, 0.35]))]
    if kind == "counter":
        long, deep = float(rng.uniform(2.0, 6.0)), float(rng.uniform(0.5, 0.8))
    elif kind == "island":
        long, deep = (float(v) for v in rng.uniform(1.0, 3.0, 2))
    else:
        long, deep = float(rng.uniform(2.0, 5.0)), round(float(rng.uniform(0.1, 0.2)), 2)
    along_x = rng.random() < 0.5
    w, h = (long, deep) if along_x else (deep, long)
    # On a small floor, pieces shrink to leave the aisles along the walls.
    room_x, room_y = inner[2] - inner[0] - 2 * AISLE, inner[3] - inner[1] - 2 * AISLE
    w, h = min(w, room_x - 0.1), min(h, room_y - 0.1)
    if w < 0.1 or h < 0.1:
        return []
    x = between(rng, inner[0] + AISLE, inner[2] - AISLE - w)
    y = between(rng, inner[1] + AISLE, inner[3] - AISLE - h)
    x, y, w, h = snap(x), snap(y), max(snap(w), 0.1), max(snap(h), 0.1)
    parts = [Block(kind, x, y, round(x + w, 4), round(y + h, 4))]
    if kind == "counter" and rng.random() < 0.3:
        arm = snap(float(rng.uniform(1.0, 2.5)))
        if along_x:
            parts.append(Block(kind, x, round(y + h, 4), round(x + h, 4), round(y + h + arm, 4)))
        else:
            parts.append(Block(kind, round(x + w, 4), y, round(x + w + arm, 4), round(y + w, 4)))
    return parts


def _clear(parts: list[Block], placed: list[tuple[float, float, float, float]],
           inner: tuple[float, float, float, float]) -> bool:
    for p in parts:
        if p.x0 < inner[0] + AISLE or p.y0 < inner[1] + AISLE or \
                p.x1 > inner[2] - AISLE or p.y1 > inner[3] - AISLE:
            return False
        for q in placed:
            if p.x0 < q[2] + AISLE and q[0] < p.x1 + AISLE and \
                    p.y0 < q[3] + AISLE and q[1] < p.y1 + AISLE:
                return False
    return True


def draw(rng: np.random.Generator, spec: LayoutSpec) -> Plan:
    """Draw a ``hall`` layout."""
    t = spec.outer_thickness
    b = spec.bounds
    inner = (b[0] + 0.5 * t, b[1] + 0.5 * t, b[2] - 0.5 * t, b[3] - 0.5 * t)
    thickness = line_thicknesses(rng, [b], b, spec.wall_thickness, t)
    blocks = walls([b], b, set(), (), thickness)
    pillars, columns = _pillars(rng, inner)
    placed = [(p.x0, p.y0, p.x1, p.y1) for p in pillars]
    placed += [(c.x - c.radius, c.y - c.radius, c.x + c.radius, c.y + c.radius) for c in columns]
    furniture: list[Block] = []
    target = COVER * (inner[2] - inner[0]) * (inner[3] - inner[1])
    covered = 0.0
    for _ in range(400):
        if covered >= target:
            break
        parts = _piece(rng, inner)
        if parts and _clear(parts, placed, inner):
            furniture += parts
            placed += [(p.x0, p.y0, p.x1, p.y1) for p in parts]
            covered += sum((p.x1 - p.x0) * (p.y1 - p.y0) for p in parts)
    gx = np.arange(inner[0] + 1.0, inner[2] - 0.99, 1.0)
    gy = np.arange(inner[1] + 1.0, inner[3] - 0.99, 1.0)
    anchors = np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1).reshape(-1, 2).round(3)
    return Plan(tuple(blocks + pillars + furniture), tuple(columns), (), anchors)
