"""The points the safety layer keeps a rectangle from: the ray hits, and the wall between them.

The layer keeps the outline a floor from each point it knows. A circle's round side cannot
reach between two hits of one wall, but a rectangle's corner can: between hits ``d`` apart it
could touch the wall itself, ``d / 2`` from either. So for a rectangle the straight line
between two neighbouring hits of one surface is filled with points (:func:`wall_points`,
:func:`wall_discs`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from apf_mj.nav.jit import kernel

JOIN = 0.2
"""Neighbouring ray hits at most this far apart [m] are taken for one surface by
:func:`wall_points`: a rectangle's corner could otherwise slip between them."""
FILL = 0.02
"""Spacing of the points :func:`wall_points` puts between two hits of one surface [m]."""

@kernel
def wall_points(hits: np.ndarray, outline: Any) -> np.ndarray:
    """The finite rows of ray-ordered ``hits`` (N, 2) [m] (NaN where a ray hit nothing), filled.

    The layer keeps the outline a floor ``f`` from each point, but a rectangle's corner is
    sharp: between two hits ``d`` apart on one wall it could reach the wall itself, ``d / 2``
    from either. For a rectangle, the straight line between two neighbouring hits at most
    :data:`JOIN` apart is therefore filled with points at most :data:`FILL` apart, after the
    hits, so that a corner kept ``f`` from them stays ``sqrt(f^2 - FILL^2 / 4)`` (0.017 m for
    ``f`` = 0.02 m) from the line. A circle cannot reach between two points that way (its side
    is round): its hits are the points.

    Returns:
        The finite hits in order, then the points between them, shape (K + M, 2) [m].
    """
    return wall_discs(hits, np.zeros(len(hits)), outline)[0]


@kernel
def wall_discs(hits: np.ndarray, slack: np.ndarray, outline: Any
               ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`wall_points`' points, and the radius of each from each hit's ``slack`` (N,) [m].

    A hit keeps its own radius; a point between two hits takes the larger of theirs.

    Returns:
        The points (K + M, 2) [m] and their radii (K + M,) [m].
    """
    n = len(hits)
    count, extra = 0, 0
    for i in range(n):
        if math.isfinite(hits[i, 0]):
            count += 1
            if outline[2] and i + 1 < n and math.isfinite(hits[i + 1, 0]):
                d = math.hypot(hits[i + 1, 0] - hits[i, 0], hits[i + 1, 1] - hits[i, 1])
                if FILL < d <= JOIN:
                    extra += int(math.ceil(d / FILL)) - 1
    points = np.empty((count + extra, 2))
    radii = np.empty(count + extra)
    k, m = 0, count
    for i in range(n):
        if not math.isfinite(hits[i, 0]):
            continue
        points[k, 0], points[k, 1] = hits[i, 0], hits[i, 1]
        radii[k] = slack[i]
        k += 1
        if outline[2] and i + 1 < n and math.isfinite(hits[i + 1, 0]):
            dx, dy = hits[i + 1, 0] - hits[i, 0], hits[i + 1, 1] - hits[i, 1]
            d = math.hypot(dx, dy)
            if FILL < d <= JOIN:
                pieces = int(math.ceil(d / FILL))
                wider = max(slack[i], slack[i + 1])
                for q in range(1, pieces):
                    points[m, 0] = hits[i, 0] + dx * q / pieces
                    points[m, 1] = hits[i, 1] + dy * q / pieces
                    radii[m] = wider
                    m += 1
    return points, radii
