"""The occupancy grid's evidence, array at a time.

:class:`Grid` is an :class:`~apf_mj.nav.mapping.OccupancyGrid` that takes its scans, marks,
guesses and carves in NumPy.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mj.nav.grid_cells import HIT, LEAST, MOST, PASS
from apf_mj.nav.mapping import OccupancyGrid, wall_labels


class Grid(OccupancyGrid):
    """An occupancy grid whose evidence changes array at a time."""

    def mark(self, points: np.ndarray) -> int:
        """Ray ends at points (K, 2) [m]: their cells gain HIT; NaN rows are skipped."""
        cells, points = self._cells_of(points, with_points=True)
        if len(cells) == 0:
            return 0
        self.surface[cells[:, 0], cells[:, 1]] = points
        cells = self._unique(cells)
        value = self.evidence[cells[:, 0], cells[:, 1]].astype(np.int16)
        self.evidence[cells[:, 0], cells[:, 1]] = np.minimum(np.maximum(value, 0) + HIT, MOST)
        return self._settle(cells)

    def guess(self, points: np.ndarray) -> int:
        """Points (K, 2) [m] probably on an obstacle: unknown cells among them become occupied."""
        cells, points = self._cells_of(points, with_points=True)
        if len(cells) == 0:
            return 0
        unknown = self.evidence[cells[:, 0], cells[:, 1]] == 0
        self.surface[cells[unknown, 0], cells[unknown, 1]] = points[unknown]
        cells = self._unique(cells[unknown])
        self.evidence[cells[:, 0], cells[:, 1]] = 1
        return self._settle(cells)

    def carve(self, origin: np.ndarray, ends: np.ndarray, short: float) -> int:
        """Rays from ``origin`` (2,) to ``ends`` (K, 2) [m]: the cells they pass lose PASS."""
        ends = np.asarray(ends, dtype=float).reshape(-1, 2)
        ends = ends[np.all(np.isfinite(ends), axis=1)]
        if len(ends) == 0:
            return 0
        offsets = ends - origin
        lengths = np.hypot(offsets[:, 0], offsets[:, 1])
        keep = lengths > short
        if not keep.any():
            return 0
        offsets, lengths = offsets[keep], lengths[keep]
        step = 0.7 * self.resolution
        count = int(math.ceil(float(lengths.max() - short) / step)) + 1
        along = np.arange(count) * step  # (S,)
        inside = along[None, :] <= (lengths - short)[:, None]  # (K, S)
        direction = offsets / lengths[:, None]
        samples = origin + direction[:, None, :] * along[None, :, None]
        cells = self._cells_of(samples[inside])
        return self._pass_through(cells)

    def _pass_through(self, cells: np.ndarray) -> int:
        """Rays passed through ``cells`` (K, 2): they lose PASS, as :meth:`carve` says."""
        if len(cells) == 0:
            return 0
        cells = self._unique(cells)
        value = self.evidence[cells[:, 0], cells[:, 1]].astype(np.int16)
        # A cell a ray ended in stays: the world is static, and a ray grazing a wall at a
        # shallow angle passes through the wall's cells well before its own hit.
        seen = value >= HIT
        self.evidence[cells[:, 0], cells[:, 1]] = np.where(seen, value,
                                                           np.maximum(value - PASS, LEAST))
        return -self._settle(cells)

    def _unique(self, cells: np.ndarray) -> np.ndarray:
        """The distinct cells among ``cells`` (K, 2), by their flat index (a 1D sort is fast)."""
        flat = np.unique(cells[:, 0] * self.shape[1] + cells[:, 1])
        return np.stack((flat // self.shape[1], flat % self.shape[1]), axis=1)

    def _cells_of(self, points: np.ndarray, with_points: bool = False):
        """Cells of the finite points (K, 2) [m], growing the grid to hold them with room.

        With ``with_points``, also the finite points themselves, row for row.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        points = points[np.all(np.isfinite(points), axis=1)]
        cells = np.floor((points - self.origin) / self.resolution).astype(int)
        if len(points) and self._too_near_the_edge(cells):
            self.fit(points, self.inflation + self.comfort + 2 * self.resolution)
            cells = np.floor((points - self.origin) / self.resolution).astype(int)
        cells = cells.reshape(-1, 2)
        return (cells, points) if with_points else cells

    def _too_near_the_edge(self, cells: np.ndarray) -> bool:
        """Whether any of ``cells`` (K >= 1, 2) is too near the edge to grow its bands around it."""
        room = int(math.ceil((self.inflation + self.comfort) / self.resolution)) + 1
        return bool(cells.min() < room or np.any(cells.max(axis=0) >= np.array(self.shape) - room))

    def _settle(self, cells: np.ndarray) -> int:
        """Bring ``occupied`` and the counts up to date at ``cells`` after their evidence changed.

        Returns:
            Cells that became occupied less cells that stopped being occupied.
        """
        if len(cells) == 0:
            return 0
        now = self.evidence[cells[:, 0], cells[:, 1]] > 0
        was = self.occupied[cells[:, 0], cells[:, 1]]
        changed = now != was
        if not changed.any():
            return 0
        cells, sign = cells[changed], np.where(now[changed], 1, -1).astype(np.int16)
        self.occupied[cells[:, 0], cells[:, 1]] = now[changed]
        shape = np.array(self.shape)
        for disc, count in zip(self._discs, self._counts, strict=True):
            grown = (cells[:, None, :] + disc[None, :, :]).reshape(-1, 2)
            signs = np.repeat(sign, len(disc))
            inside = np.all((grown >= 0) & (grown < shape), axis=1)
            np.add.at(count, (grown[inside, 0], grown[inside, 1]), signs[inside])
        self.version += 1
        return int(sign.sum())

    def take_scan(self, origin: np.ndarray, carved: np.ndarray, short: float, hits: np.ndarray,
                  labels: np.ndarray | None, widest: float) -> None:
        """One scan: carve rays, mark their hits, and guess the walls between sparse rays."""
        carved = np.asarray(carved, dtype=float).reshape(-1, 2)
        hits = np.asarray(hits, dtype=float).reshape(-1, 2)
        _, guess = wall_labels(hits, labels)
        if len(carved):
            self.carve(origin, carved, short)
        self.mark(hits)
        if guess:
            assert labels is not None  # guess says so
            nxt = np.roll(np.arange(len(hits)), -1)
            # Rays with one label >= 0 both hit, so both points are finite.
            same = (labels >= 0) & (labels == labels[nxt])
            starts, ends = hits[same], hits[nxt][same]
            step = ends - starts
            length2 = np.einsum("ij,ij->i", step, step)
            near = (length2 > self.resolution ** 2) & (length2 <= widest ** 2)
            self.mark_segments(starts[near], ends[near])

    def mark_segments(self, starts: np.ndarray, ends: np.ndarray) -> int:
        """Guess the cells along segments ``starts[k] -> ends[k]`` (K, 2) [m] occupied."""
        starts = np.asarray(starts, dtype=float).reshape(-1, 2)
        ends = np.asarray(ends, dtype=float).reshape(-1, 2)
        if len(starts) == 0:
            return 0
        longest = float(np.max(np.linalg.norm(ends - starts, axis=1)))
        steps = max(1, int(math.ceil(longest / (0.5 * self.resolution))))
        t = np.linspace(0.0, 1.0, steps + 1)[None, :, None]
        samples = starts[:, None, :] + t * (ends - starts)[:, None, :]
        return self.guess(samples.reshape(-1, 2))
