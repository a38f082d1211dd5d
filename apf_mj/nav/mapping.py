"""An occupancy grid built online from range rays, and its navigation function.

The navigation function by fast marching (:mod:`apf_mj.nav.marching`). Each cell holds
evidence (:mod:`apf_mj.nav.grid_cells`): a ray that ends in it adds :data:`HIT` (a hit is
strong evidence), a ray that passes through it takes :data:`PASS` away (free space carved
along the ray), and a wall drawn between two neighbouring hits of one obstacle (what lies
between sparse rays) marks its cells weakly, so the first ray that passes through such a guess
opens it again; carving never opens a cell a ray ended in (:mod:`apf_mj.nav.grid_scan`). A
cell with positive evidence is occupied; unknown cells count as free, the optimistic
assumption of planners in unknown worlds.

Occupied cells are grown by ``inflation`` (the robot's radius plus a margin) into the cells the
robot's centre must avoid (``blocked``), and by ``inflation + comfort`` and half that into two
bands where travel is slower, so the cheapest way keeps off walls where there is room. All three
are counts of occupied cells within their radius, kept up to date cell by cell as evidence
changes, so a replan costs one fast-marching pass. The navigation function is the travel time
to the goal through the unblocked cells: it has no local minimum but the goal, so descending it
leads out of any trap the map shows (:mod:`apf_mj.nav.grid_walks`).

The grid's arrays live in one record, :attr:`OccupancyGrid.arrays`, which the kernels take; the
grid makes it again when it grows.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.nav import grid_cells, grid_plan, grid_scan, grid_walks
from apf_mj.nav.grid_cells import HIT, LEAST, MOST, PASS, GridArrays, band_discs
from apf_mj.nav.grid_scan import wall_labels
from apf_mj.nav.marching import Marcher

__all__ = ["HIT", "LEAST", "MOST", "PASS", "OccupancyGrid", "wall_labels"]


def _grown(cells: np.ndarray, shape: tuple[int, int], at: tuple[int, int]) -> np.ndarray:
    """``cells`` within zeros of ``shape`` along the first two axes, its first cell at ``at``.

    What ``np.pad`` with zeros makes, without its cost per call (a grid grows often).
    """
    grown = np.zeros((*shape, *cells.shape[2:]), dtype=cells.dtype)
    grown[at[0]:at[0] + cells.shape[0], at[1]:at[1] + cells.shape[1]] = cells
    return grown


class OccupancyGrid:
    """A square-cell grid over the plane that grows to fit what it is given.

    Cell ``(i, j)`` covers ``origin + resolution * [i, i+1) x [j, j+1)``. The kernels take the
    grid as ``arrays`` (:class:`~apf_mj.nav.grid_cells.GridArrays`), which it makes again as
    it grows: its arrays change in place, never by assignment.
    """

    def __init__(self, resolution: float, inflation: float, lower: np.ndarray,
                 upper: np.ndarray, comfort: float = 0.0) -> None:
        """An empty grid covering the box ``lower``..``upper`` [m].

        Args:
            resolution: Cell size [m].
            inflation: Radius occupied cells are grown by for planning [m].
            lower: Lower corner (x, y) [m].
            upper: Upper corner (x, y) [m].
            comfort: Width of the slow bands beyond the inflation [m]; 0 for none.
        """
        if not (math.isfinite(resolution) and resolution > 0):
            raise ParameterError(f"grid resolution must be finite and > 0, got {resolution}")
        if not (math.isfinite(inflation) and inflation >= 0):
            raise ParameterError(f"grid inflation must be finite and >= 0, got {inflation}")
        if not (math.isfinite(comfort) and comfort >= 0):
            raise ParameterError(f"grid comfort must be finite and >= 0, got {comfort}")
        self.resolution = resolution
        self.inflation = inflation
        self.comfort = comfort
        self._discs = band_discs(inflation, comfort, resolution)
        self.origin = np.floor(np.asarray(lower, dtype=float) / resolution) * resolution
        self.origin.flags.writeable = False  # moves only as the grid grows (a new array)
        shape = np.maximum(np.ceil((np.asarray(upper, dtype=float) - self.origin)
                                   / resolution).astype(int), 1)
        self._counts = [np.zeros(shape, dtype=np.int16) for _ in self._discs]
        self._lay_out(np.zeros(shape, dtype=np.int8), np.zeros(shape, dtype=bool),
                      np.zeros((*shape, 2), dtype=float))
        self.version = 0

    def _lay_out(self, evidence: np.ndarray, occupied: np.ndarray, surface: np.ndarray) -> None:
        """Make :attr:`arrays` of these cells, the counts and the origin as they are now."""
        counts, discs = self._counts, self._discs
        bands = len(counts)
        inner, outer = (counts[1], counts[2]) if bands == 3 else (counts[0], counts[0])
        inner_disc, outer_disc = (discs[1], discs[2]) if bands == 3 else (discs[0], discs[0])
        self.arrays = GridArrays(
            evidence, occupied, surface, counts[0], inner, outer, bands, discs[0], inner_disc,
            outer_disc, np.zeros(evidence.size + 1, dtype=np.int32), float(self.origin[0]),
            float(self.origin[1]), self.resolution,
            int(math.ceil((self.inflation + self.comfort) / self.resolution)) + 1)

    @property
    def evidence(self) -> np.ndarray:
        """Each cell's evidence (ni, nj), int8: > 0 occupied, 0 unknown, < 0 seen free."""
        return self.arrays.evidence

    @property
    def occupied(self) -> np.ndarray:
        """Whether each cell is occupied (ni, nj)."""
        return self.arrays.occupied

    @property
    def surface(self) -> np.ndarray:
        """Where each occupied cell was last seen (ni, nj, 2) [m]: a hit, or a guessed point."""
        return self.arrays.surface

    @property
    def shape(self) -> tuple[int, int]:
        """Cells along x and y."""
        return self.arrays.occupied.shape

    @property
    def blocked(self) -> np.ndarray:
        """Cells the robot's centre must avoid: within ``inflation`` of an occupied cell."""
        return self._counts[0] > 0

    @property
    def inflated_counts(self) -> np.ndarray:
        """Occupied cells within ``inflation`` of each cell (> 0: ``blocked``), the grid's own."""
        return self._counts[0]

    def band_counts(self, band: int) -> np.ndarray:
        """The counts of occupied cells within band ``band`` of each cell (> 0: in the band).

        Band 0 is the inflation (blocked cells), 1 and 2 the inner and outer comfort bands;
        without comfort bands, every band is the inflation.
        """
        return self._counts[band if band < len(self._counts) else 0]

    def speed(self) -> np.ndarray:
        """Relative travel speed of every cell: 1 in the open, slower near walls [-]."""
        return grid_plan.speeds(self.arrays)

    def cell(self, point: np.ndarray) -> tuple[int, int]:
        """The cell holding a point (2,) [m]."""
        x, y = float(point[0]), float(point[1])
        if math.isfinite(x) and math.isfinite(y):  # in plain floats: NumPy's numbers, cheaper
            origin, resolution = self.origin, self.resolution
            return (math.floor((x - float(origin[0])) / resolution),
                    math.floor((y - float(origin[1])) / resolution))
        i, j = np.floor((np.asarray(point) - self.origin) / self.resolution).astype(int)
        return int(i), int(j)

    def centre(self, cell: tuple[int, int]) -> np.ndarray:
        """Centre of a cell [m]."""
        return self.origin + (np.asarray(cell, dtype=float) + 0.5) * self.resolution

    def fit(self, points: np.ndarray, margin: float) -> None:
        """Grow the grid so that ``points`` (K, 2) lie at least ``margin`` [m] inside it."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(points) == 0:
            return
        res = self.resolution
        if len(points) == 1:  # the common call, well inside: in plain floats, cheaper
            x, y = float(points[0, 0]), float(points[0, 1])
            ox, oy = float(self.origin[0]), float(self.origin[1])
            ni, nj = self.shape
            if ox <= x - margin and x + margin <= ox + ni * res \
                    and oy <= y - margin and y + margin <= oy + nj * res:
                return
        lower = np.floor((points.min(axis=0) - margin) / res) * res
        upper = self.origin + np.array(self.shape) * res
        upper = np.maximum(upper, points.max(axis=0) + margin)
        lower = np.minimum(lower, self.origin)
        before = np.round((self.origin - lower) / res).astype(int)
        shape = np.ceil((upper - lower) / res - 1e-9).astype(int)
        after = shape - before - np.array(self.shape)
        if np.any(before > 0) or np.any(after > 0):
            at = (int(before[0]), int(before[1]))
            grown = (at[0] + self.shape[0] + max(int(after[0]), 0),
                     at[1] + self.shape[1] + max(int(after[1]), 0))
            arrays = self.arrays
            self._counts = [_grown(count, grown, at) for count in self._counts]
            self.origin = lower
            self.origin.flags.writeable = False
            self._lay_out(_grown(arrays.evidence, grown, at), _grown(arrays.occupied, grown, at),
                          _grown(arrays.surface, grown, at))
            self.version += 1

    def _room(self) -> float:
        """How far inside the grid [m] it grows to hold what lies too near its edge."""
        return self.inflation + self.comfort + 2 * self.resolution

    def _cells_of(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The cells of the finite points (K, 2) [m] and those points, grown into the grid."""
        points = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
        cells, finite = grid_cells.cells_of(self.arrays, points)
        if len(cells) and grid_cells.near_edge(self.arrays, cells):
            self.fit(finite, self._room())
            cells, finite = grid_cells.cells_of(self.arrays, finite)
        return cells, finite

    def mark(self, points: np.ndarray) -> int:
        """Ray ends at points (K, 2) [m]: their cells gain :data:`HIT`; NaN rows are skipped.

        Returns:
            How many cells became occupied.
        """
        cells, points = self._cells_of(points)
        changed, net = grid_scan.mark_cells(self.arrays, cells, points)
        self.version += changed
        return int(net)

    def guess(self, points: np.ndarray) -> int:
        """Points (K, 2) [m] probably on an obstacle: unknown cells among them become occupied.

        Cells a ray has passed through keep their evidence.

        Returns:
            How many cells became occupied.
        """
        cells, points = self._cells_of(points)
        changed, net = grid_scan.guess_cells(self.arrays, cells, points)
        self.version += changed
        return int(net)

    def mark_segments(self, starts: np.ndarray, ends: np.ndarray) -> int:
        """Guess the cells along segments ``starts[k] -> ends[k]`` (K, 2) [m] occupied.

        As :meth:`guess`, of points every half cell or less along each.
        """
        starts = np.ascontiguousarray(starts, dtype=float).reshape(-1, 2)
        ends = np.ascontiguousarray(ends, dtype=float).reshape(-1, 2)
        points, _ = grid_scan.segment_points(starts, ends, float(self.origin[0]),
                                             float(self.origin[1]), self.resolution)
        return self.guess(points)

    def carve(self, origin: np.ndarray, ends: np.ndarray, short: float) -> int:
        """Rays from ``origin`` (2,) to ``ends`` (K, 2) [m]: the cells they pass lose :data:`PASS`.

        Cells that a ray ended in keep their evidence.

        Each ray is carved up to ``short`` [m] before its end, so that a ray grazing a wall
        near its hit does not open the wall. NaN rows are skipped.

        Returns:
            How many cells stopped being occupied.
        """
        x, y = float(origin[0]), float(origin[1])
        ends = np.ascontiguousarray(ends, dtype=float).reshape(-1, 2)
        cells, box = grid_scan.carved_cells(self.arrays, x, y, ends, float(short))
        if len(cells) and grid_cells.near_edge(self.arrays, cells):
            self.fit(box.reshape(2, 2), self._room())
            cells, _ = grid_scan.carved_cells(self.arrays, x, y, ends, float(short))
        changed, net = grid_scan.pass_through(self.arrays, cells)
        self.version += changed
        return -int(net)

    def _settle(self, cells: np.ndarray) -> int:
        """Bring ``occupied`` and the counts up to date at ``cells`` after their evidence changed.

        Returns:
            Cells that became occupied less cells that stopped being occupied.
        """
        cells = np.ascontiguousarray(cells, dtype=np.int64).reshape(-1, 2)
        changed, net = grid_cells.settle_cells(self.arrays, cells)
        self.version += changed
        return int(net)

    def forget(self, cells: np.ndarray) -> None:
        """Forget what ``cells`` (K, 2) hold: none is occupied, as if unknown or seen free."""
        if len(cells):
            rows, columns = cells[:, 0], cells[:, 1]
            self.evidence[rows, columns] = np.minimum(self.evidence[rows, columns], 0)
            self._settle(cells)

    def forget_guesses(self) -> int:
        """Forget every wall guessed between hits (evidence 1): those cells are unknown again.

        Returns:
            How many cells were forgotten.
        """
        guessed = np.argwhere(self.evidence == 1)
        self.forget(guessed)
        return len(guessed)

    def narrow(self, inflation: float) -> None:
        """Grow the occupied cells by ``inflation`` [m] from now on, less than before.

        The evidence stays; the blocked cells and the bands are counted again. For a gap that
        the cells shut: a wall's cell stands for a surface seen anywhere in it, up to half a
        cell nearer the gap than the cell's centre, so a gap as wide as the robot can have no
        unblocked cell across it.

        Raises:
            ParameterError: ``inflation`` is negative, or no less than the inflation now.
        """
        if not (math.isfinite(inflation) and 0 <= inflation < self.inflation):
            raise ParameterError(f"a grid narrows to an inflation in [0, {self.inflation}), "
                                 f"got {inflation}")
        res, comfort, shape = self.resolution, self.comfort, self.shape
        self.inflation = inflation
        self._discs = band_discs(inflation, comfort, res)
        self._counts = [np.zeros(shape, dtype=np.int16) for _ in self._discs]
        evidence, surface = self.evidence, self.surface
        self._lay_out(evidence, np.zeros(shape, dtype=bool), surface)
        self._settle(np.argwhere(evidence > 0))
        self.version += 1

    def clear_along(self, starts: np.ndarray, ends: np.ndarray,
                    radius: float | np.ndarray) -> int:
        """Forget what was seen within ``radius`` [m] of segments ``starts[k] -> ends[k]`` (K, 2).

        An occupied cell whose surface point lies that near a segment is unknown again
        (evidence 0): a mover's way, whose hits were marked before it was known to move.
        ``radius`` is one for all the segments, or one for each (K,).

        Returns:
            How many cells stopped being occupied.
        """
        starts = np.asarray(starts, dtype=float).reshape(-1, 2)
        ends = np.asarray(ends, dtype=float).reshape(-1, 2)
        radii = np.broadcast_to(np.asarray(radius, dtype=float), (len(starts),))
        cleared = []
        for a, b, reach in zip(starts, ends, radii.tolist(), strict=True):
            lo = np.floor((np.minimum(a, b) - reach - self.origin) / self.resolution)
            hi = np.ceil((np.maximum(a, b) + reach - self.origin) / self.resolution)
            i0, j0 = np.maximum(lo.astype(int), 0)
            i1, j1 = np.minimum(hi.astype(int) + 1, self.shape)
            if i0 >= i1 or j0 >= j1:
                continue
            window = self.occupied[i0:i1, j0:j1]
            p = self.surface[i0:i1, j0:j1] - a
            d = b - a
            u = np.clip((p @ d) / max(float(d @ d), 1e-12), 0.0, 1.0)
            near = window & (np.hypot(*np.moveaxis(p - u[..., None] * d, -1, 0)) <= reach)
            cleared.append(np.argwhere(near) + (i0, j0))
        cells = np.concatenate(cleared) if cleared else np.zeros((0, 2), dtype=int)
        if not len(cells):
            return 0
        # Each cell once: a cell near several segments (a mover's trail crosses itself, or
        # stands about) would else lose its share of its neighbours' counts once per segment.
        cells = np.unique(cells, axis=0)
        self.evidence[cells[:, 0], cells[:, 1]] = np.minimum(
            self.evidence[cells[:, 0], cells[:, 1]], 0)
        return -self._settle(cells)

    def clear_seen(self, origin: np.ndarray, hits: np.ndarray, beyond: float,
                   width: float, come_out: bool = False) -> int:
        """Forget the cells whose surface point a ray from ``origin`` (2,) [m] passed through.

        :func:`~apf_mj.nav.grid_scan.clear_seen_through` of the rays to ``hits`` (N, 2) [m].

        Returns:
            How many cells stopped being occupied.
        """
        changed, net = grid_scan.clear_seen_through(
            self.arrays, float(origin[0]), float(origin[1]), np.ascontiguousarray(
                hits, dtype=float).reshape(-1, 2), float(beyond), float(width), bool(come_out))
        self.version += changed
        return -int(net)

    def blocked_on_line(self, position: np.ndarray, goal: np.ndarray, reach: float) -> bool:
        """Whether a blocked cell lies on the line from ``position`` to ``goal`` within ``reach``.

        Not where ``position`` [m] itself is blocked (the robot is already inside a margin).
        """
        to_goal = goal - position
        distance = float(np.linalg.norm(to_goal))
        reach = min(distance, reach)
        if reach <= 0:
            return False
        steps = np.arange(0.0, reach, 0.5 * self.resolution)
        points = position + np.outer(steps / distance, to_goal)
        cells = np.floor((points - self.origin) / self.resolution).astype(int)
        inside = np.all((cells >= 0) & (cells < np.array(self.shape)), axis=1)
        cells = cells[inside]
        start = self.cell(position)
        blocked = self.blocked
        if 0 <= start[0] < self.shape[0] and 0 <= start[1] < self.shape[1] and blocked[start]:
            return False  # already inside a margin: the field's repulsion handles it
        return bool(blocked[cells[:, 0], cells[:, 1]].any())

    def take_scan(self, origin: np.ndarray, carved: np.ndarray, short: float, hits: np.ndarray,
                  labels: np.ndarray | None, widest: float, sigma: float = 0.0) -> None:
        """One scan: carve rays, mark their hits, and guess the walls between sparse rays.

        :meth:`carve` of the rays from ``origin`` (2,) to ``carved`` (K, 2) [m] (some of the
        scan's hits, or none) up to ``short`` [m] before their ends; :meth:`mark` of ``hits``
        (N, 2) [m], NaN where a ray hit nothing; then, given the rays' obstacle ``labels`` (N,),
        :meth:`guess` of the walls between each hit and the next of the same label (the rays in
        order round the scan), where they lie more than a cell and at most ``widest`` [m] apart:
        hits less than a cell apart already mark the cells between them, and a gap wider than
        ``widest`` (the robot) is never guessed shut; with a range noise ``sigma`` [m] over 0,
        :func:`~apf_mj.nav.grid_scan.clear_noise`. In one call
        (:func:`~apf_mj.nav.grid_scan.scan_into_map`), unless the grid must grow for the scan:
        then step by step, each growing the grid as it needs.
        """
        x, y = float(origin[0]), float(origin[1])
        carved = np.ascontiguousarray(carved, dtype=float).reshape(-1, 2)
        hits = np.ascontiguousarray(hits, dtype=float).reshape(-1, 2)
        kernel_labels, guess = wall_labels(hits, labels)
        changes = grid_scan.scan_into_map(self.arrays, x, y, carved, float(short), hits,
                                          kernel_labels, guess, float(widest), float(sigma))
        if changes >= 0:
            self.version += changes
            return
        if len(carved):
            self.carve(origin, carved, short)
        self.mark(hits)
        if guess:
            self.guess(grid_scan.wall_points(self.arrays, hits, kernel_labels, float(widest))[0])
        if sigma > 0:
            self.version += int(grid_scan.clear_noise(self.arrays, x, y, hits, float(sigma))[0])

    def nearest_occupied(self, position: np.ndarray, reach: float,
                         sectors: int = 16) -> np.ndarray:
        """The nearest occupied cell centre in each of ``sectors`` directions within ``reach``.

        Each direction contributes at most one point, so a long wall near the robot acts like a
        few obstacles, not like every cell of it.

        Returns:
            Points (K, 2) [m], K <= ``sectors``.
        """
        return grid_walks.nearest_occupied(self.arrays, float(position[0]),
                                           float(position[1]), float(reach), int(sectors))

    def navigation(self, goal: np.ndarray, comfort: float | None = None,
                   narrow: float = 0.0) -> np.ma.MaskedArray:
        """Travel cost from every free cell to ``goal`` [m], masked where unreachable.

        :func:`~apf_mj.nav.grid_plan.navigation` of this grid, which says more.
        """
        return grid_plan.navigation(self, goal, comfort, narrow)

    def travel_costs(self, goal: np.ndarray, narrow: float = 0.0,
                     near: tuple[np.ndarray, float] | None = None, room: float = 0.0,
                     marcher: Marcher | None = None, keep: float = 0.0) -> np.ndarray:
        """:meth:`navigation` of a grid with comfort bands, inf where unreachable, unmasked.

        :func:`~apf_mj.nav.grid_plan.travel_costs` of this grid, which says more.
        """
        return grid_plan.travel_costs(self, goal, narrow, near, room, marcher, keep)

    def _planning_mask(self, goal: np.ndarray) -> tuple[np.ndarray, tuple[int, int]]:
        """The cells a plan to ``goal`` never enters (a new array), and the goal's cell.

        The grid grows to hold the goal first.
        """
        return grid_plan.goal_mask(self, goal)

    def descend(self, distance: np.ma.MaskedArray, start: np.ndarray,
                length: float) -> tuple[np.ndarray, float] | None:
        """Follow the navigation function down from ``start`` for about ``length`` [m].

        When ``start`` lies in a blocked cell, the descent begins at the nearest reachable cell.

        Returns:
            The point reached [m] and the remaining distance to the goal from ``start`` [m];
            None when nothing near ``start`` is reachable.
        """
        found = self.way(distance, start, length)
        if found is None:
            return None
        points, remaining = found
        return points[-1], remaining

    def way(self, distance: np.ndarray, start: np.ndarray,
            length: float) -> tuple[np.ndarray, float] | None:
        """The cells down the navigation function from ``start`` for about ``length`` [m].

        ``distance`` is the navigation function, masked or with inf where unreachable (then it
        is used as it is, without a copy). The way begins at the nearest reachable cell in
        sight of ``start``'s, within 2 m (:func:`~apf_mj.nav.grid_walks.way`).

        Returns:
            The centres of the cells passed, from the first (K, 2) [m], and the remaining
            distance to the goal from ``start`` [m]; None when nothing near ``start`` is
            reachable.
        """
        values = np.ascontiguousarray(np.ma.filled(distance, np.inf), dtype=float)
        found, remaining = grid_walks.way(self.arrays, values, float(start[0]),
                                          float(start[1]), float(length))
        if not len(found):
            return None
        return self.origin + (found + 0.5) * self.resolution, float(remaining)

    def clear_line(self, start: np.ndarray, ends: np.ndarray, skip: float = 0.0,
                   band: int = 0) -> np.ndarray:
        """Whether the straight line from ``start`` to each of ``ends`` (K, 2) misses blocked cells.

        The first ``skip`` [m] of each line is not checked (the robot may stand in a margin).
        With ``band`` 1 or 2 (and comfort bands), the line must also keep out of the inner or
        outer comfort band.

        Returns:
            One flag per end, shape (K,).
        """
        ends = np.ascontiguousarray(ends, dtype=float).reshape(-1, 2)
        return grid_walks.clear_line(self.arrays, int(band), float(start[0]), float(start[1]),
                                     ends, float(skip))
