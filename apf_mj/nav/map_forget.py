"""What escape's map forgets among movers when it shows no way: the small blobs of cells.

A person who stood for a while before the tracker knew them to move leaves cells in the map
that only a ray through their very surface points clears (``map_clear``). With 36 rays that
may never happen, and a door a person stood in stays shut. When the map shows no way to the
goal, or a robot boxed in has waited, among movers, escape forgets every blob of occupied
cells (8-connected) small enough to be a person: no wall is that small, and a post or a
table leg forgotten is seen and mapped again as the robot comes near.
"""

from __future__ import annotations

import numpy as np

BLOB_SIZE = 0.6
"""A blob forgotten fits in a square this wide [m]: a person of 0.25 m radius, and a cell of
slack on each side."""

BLOB_PERIOD = 2.0
"""Least time between two forgettings [s]: a map that shows no way asks at every update."""


def small_blobs(occupied: np.ndarray, most: int) -> np.ndarray:
    """The cells (K, 2) of the 8-connected blobs of ``occupied`` (ni, nj) at most ``most`` wide.

    A blob is kept where its cells span at most ``most`` cells along each axis. The cells are
    distinct, in blob order.
    """
    cells = np.argwhere(occupied)
    if not len(cells) or most < 1:
        return np.zeros((0, 2), dtype=np.int64)
    index = {(int(i), int(j)): k for k, (i, j) in enumerate(cells)}
    blob = np.full(len(cells), -1)
    found: list[np.ndarray] = []
    for start in range(len(cells)):
        if blob[start] >= 0:
            continue
        blob[start] = start
        members, stack = [start], [start]
        while stack:
            i, j = cells[stack.pop()]
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    k = index.get((int(i) + di, int(j) + dj))
                    if k is not None and blob[k] < 0:
                        blob[k] = start
                        members.append(k)
                        stack.append(k)
        mine = cells[members]
        span = mine.max(axis=0) - mine.min(axis=0) + 1
        if span[0] <= most and span[1] <= most:
            found.append(mine)
    return np.concatenate(found).astype(np.int64) if found else np.zeros((0, 2), dtype=np.int64)
