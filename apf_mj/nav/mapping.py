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
leads out of any trap the map shows.

The grid's arrays live in one record, :attr:`OccupancyGrid.arrays`, which the kernels take; the
grid makes it again when it grows.
"""

from __future__ import annotations

import math

import numpy as np
import skfmm

from apf_mj.errors import ParameterError
from apf_mj.nav import compiled, grid_cells, grid_scan
from apf_mj.nav.grid_cells import HIT, LEAST, MOST, PASS, GridArrays
from apf_mj.nav.grid_scan import wall_labels
from apf_mj.nav.marching import Marcher, travel_time

__all__ = ["HIT", "LEAST", "MOST", "PASS", "OccupancyGrid", "wall_labels"]


def _disc(radius_cells: float) -> np.ndarray:
    r = int(math.ceil(radius_cells))
    dx, dy = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
    keep = dx**2 + dy**2 <= radius_cells**2
    return np.stack([dx[keep], dy[keep]], axis=1)


_NEIGHBOURS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])


def _grown(cells: np.ndarray, shape: tuple[int, int], at: tuple[int, int]) -> np.ndarray:
    """``cells`` within zeros of ``shape`` along the first two axes, its first cell at ``at``.

    What ``np.pad`` with zeros makes, without its cost per call (a grid grows often).
    """
    grown = np.zeros((*shape, *cells.shape[2:]), dtype=cells.dtype)
    grown[at[0]:at[0] + cells.shape[0], at[1]:at[1] + cells.shape[1]] = cells
    return grown


class OccupancyGrid:
    """A square-cell grid over the plane that grows to fit what it is given.

    Cell ``(i, j)`` covers ``origin + resolution * [i, i+1) x [j, j+1)``.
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
        self._disc = _disc(inflation / resolution)
        self._discs = [self._disc] + ([_disc((inflation + 0.5 * comfort) / resolution),
                                       _disc((inflation + comfort) / resolution)]
                                      if comfort > 0 else [])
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
        if len(self._counts) == 3 and compiled.enabled():
            return compiled.speeds(self._counts[1], self._counts[2])
        speed = np.ones(self.shape)
        if len(self._counts) == 3:
            speed[self._counts[2] > 0] = 0.5
            speed[self._counts[1] > 0] = 0.25
        return speed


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

    def take_scan(self, origin: np.ndarray, carved: np.ndarray, short: float, hits: np.ndarray,
                  labels: np.ndarray | None, widest: float) -> None:
        """One scan: carve rays, mark their hits, and guess the walls between sparse rays.

        :meth:`carve` of the rays from ``origin`` (2,) to ``carved`` (K, 2) [m] (some of the
        scan's hits, or none) up to ``short`` [m] before their ends; :meth:`mark` of ``hits``
        (N, 2) [m], NaN where a ray hit nothing; then, given the rays' obstacle ``labels`` (N,),
        :meth:`guess` of the walls between each hit and the next of the same label (the rays in
        order round the scan), where they lie more than a cell and at most ``widest`` [m] apart:
        hits less than a cell apart already mark the cells between them, and a gap wider than
        ``widest`` (the robot) is never guessed shut. In one call
        (:func:`~apf_mj.nav.grid_scan.scan_into_map`), unless the grid must grow for the scan:
        then step by step, each growing the grid as it needs.
        """
        x, y = float(origin[0]), float(origin[1])
        carved = np.ascontiguousarray(carved, dtype=float).reshape(-1, 2)
        hits = np.ascontiguousarray(hits, dtype=float).reshape(-1, 2)
        kernel_labels, guess = wall_labels(hits, labels)
        changes = grid_scan.scan_into_map(self.arrays, x, y, carved, float(short), hits,
                                          kernel_labels, guess, float(widest))
        if changes >= 0:
            self.version += changes
            return
        if len(carved):
            self.carve(origin, carved, short)
        self.mark(hits)
        if guess:
            self.guess(grid_scan.wall_points(self.arrays, hits, kernel_labels, float(widest))[0])

    def points_near(self, position: np.ndarray, reach: float) -> np.ndarray:
        """Where the occupied cells within ``reach`` [m] of ``position`` were seen, (K, 2) [m].

        Each cell gives the last hit (or guessed point) that marked it, not its centre: a wall's
        surface, where half a cell makes the difference between clear and touching.
        """
        ii, jj = self._occupied_near(position, reach)
        return self.surface[ii, jj]

    def _occupied_near(self, position: np.ndarray, reach: float
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Indices (i, j) of the occupied cells within ``reach`` [m] of ``position`` (a square)."""
        res = self.resolution
        lo = np.maximum(np.floor((position - reach - self.origin) / res).astype(int), 0)
        hi = np.minimum(np.ceil((position + reach - self.origin) / res).astype(int) + 1,
                        np.array(self.shape))
        if np.any(lo >= hi):
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
        ii, jj = np.nonzero(self.occupied[lo[0]:hi[0], lo[1]:hi[1]])
        return ii + lo[0], jj + lo[1]

    def flat_cells(self, points: np.ndarray) -> np.ndarray:
        """Flat index of the cell of each point (K, 2) [m]; points off the grid give -1."""
        cells = np.floor((np.asarray(points, dtype=float).reshape(-1, 2) - self.origin)
                         / self.resolution)
        inside = np.all((cells >= 0) & (cells < np.array(self.shape)), axis=1)
        flat = cells[:, 0] * self.shape[1] + cells[:, 1]
        return np.where(inside, flat, -1).astype(np.intp)

    def nearest_occupied(self, position: np.ndarray, reach: float,
                         sectors: int = 16) -> np.ndarray:
        """The nearest occupied cell centre in each of ``sectors`` directions within ``reach``.

        Each direction contributes at most one point, so a long wall near the robot acts like a
        few obstacles, not like every cell of it.

        Returns:
            Points (K, 2) [m], K <= ``sectors``.
        """
        if compiled.enabled():
            return compiled.nearest_occupied(self.occupied, float(position[0]),
                                             float(position[1]), float(reach),
                                             float(self.origin[0]), float(self.origin[1]),
                                             self.resolution, int(sectors))
        ii, jj = self._occupied_near(position, reach)
        if len(ii) == 0:
            return np.zeros((0, 2))
        centres = self.origin + (np.c_[ii, jj] + 0.5) * self.resolution
        offsets = centres - position
        distance = np.hypot(offsets[:, 0], offsets[:, 1])
        near = distance <= reach
        if not near.any():
            return np.zeros((0, 2))
        centres, offsets, distance = centres[near], offsets[near], distance[near]
        sector = ((np.arctan2(offsets[:, 1], offsets[:, 0]) + math.pi)
                  / (2 * math.pi) * sectors).astype(int) % sectors
        order = np.lexsort((distance, sector))
        first = np.r_[True, np.diff(sector[order]) != 0]
        return centres[order[first]]

    def navigation(self, goal: np.ndarray, comfort: float | None = None,
                   narrow: float = 0.0) -> np.ma.MaskedArray:
        """Travel cost from every free cell to ``goal`` [m], masked where unreachable.

        Travel in the grid's comfort bands costs two and four times more than in the open, so
        the cheapest way keeps its distance from obstacles where there is room and runs down
        the middle of gaps where there is not (:meth:`travel_costs`; a grid without bands
        marches with scikit-fmm). The goal's own neighbourhood (within ``inflation``) is kept
        open unless a hit lies in it, so a goal close to an obstacle stays reachable.

        Args:
            goal: Goal position (2,) [m].
            comfort: If given and the grid has no bands, a band of this width [m] is made
                for this call from a distance transform (slower).
            narrow: If > 0, the march stops at this cost [m]; cells beyond it are masked.

        Returns:
            The cost [m] from the goal cell's centre (0 there); everything masked when the goal
            is walled in.
        """
        if len(self._counts) == 3:
            cost = self.travel_costs(goal, narrow)
            return np.ma.MaskedArray(cost, ~np.isfinite(cost))
        mask, (gi, gj) = self._planning_mask(goal)
        phi = np.ones(self.shape)
        phi[gi, gj] = -1.0
        options = {"narrow": narrow} if narrow > 0 else {}
        try:
            if comfort and mask.any():
                clearance = np.ma.filled(skfmm.distance(np.where(mask, -1.0, 1.0),
                                                        dx=self.resolution), 0.0)
                speed = 0.2 + 0.8 * np.clip(clearance / comfort, 0.0, 1.0)
                distance = skfmm.travel_time(np.ma.MaskedArray(phi, mask), speed,
                                             dx=self.resolution, **options)
            else:
                distance = skfmm.distance(np.ma.MaskedArray(phi, mask), dx=self.resolution,
                                          **options)
        except ValueError:  # nothing reachable: the goal is walled in
            return np.ma.MaskedArray(np.full(self.shape, np.inf), np.ones(self.shape, bool))
        distance = np.ma.MaskedArray(np.ma.getdata(distance) + 0.5 * self.resolution,
                                     np.ma.getmaskarray(distance))
        distance[gi, gj] = 0.0
        return distance

    def travel_costs(self, goal: np.ndarray, narrow: float = 0.0,
                     near: tuple[np.ndarray, float] | None = None, room: float = 0.0,
                     marcher: Marcher | None = None, keep: float = 0.0) -> np.ndarray:
        """:meth:`navigation` of a grid with comfort bands, inf where unreachable, unmasked.

        The fast march of :func:`~apf_mj.nav.marching.travel_time`.

        Args:
            goal: Goal position (2,) [m].
            narrow: If > 0, the march stops at this cost [m]; cells beyond it cost inf.
            near: A point (2,) [m] and a reach [m]: beyond the cheapest cost within ``reach``
                of the point (a square), the march keeps to the way there, ``room`` [m] wide
                in cost and straight line (:mod:`~apf_mj.nav.marching`), and stops ``room``
                beyond it.
            room: See ``near`` [m].
            marcher: Marches this grid's navigation functions one after another, each taking
                over what the grid's changes since the last left standing.
            keep: With ``near``, every cell within this distance [m] of its square is costed
                up to the room, on the way there or off it.

        Returns:
            The cost [m] from the goal cell's centre (0 there), a new array (the marcher's own,
            read-only, if one is given); inf everywhere when the goal is walled in.

        Raises:
            ParameterError: The grid has no comfort bands, ``near`` is not a finite point
                and reach, or ``keep`` is not finite and >= 0.
        """
        if len(self._counts) != 3:
            raise ParameterError("travel costs need a grid with comfort bands (comfort > 0)")
        if not 0 <= keep < math.inf:
            raise ParameterError(f"keep must be finite and >= 0 [m], got {keep}")
        if near is not None:
            point, reach = np.asarray(near[0], dtype=float), float(near[1])
            if point.shape != (2,) or not np.all(np.isfinite(point)):
                raise ParameterError(f"near: the point must be (x, y), finite [m], got {near[0]}")
            if not 0 <= reach < math.inf:
                raise ParameterError(f"near: the reach must be finite and >= 0 [m], got {reach}")
        mask, (gi, gj) = self._planning_mask(goal)  # the grid grows to hold the goal first
        ni, nj = self.shape
        # The march goes from cell to neighbouring cell: with every neighbour of the goal's
        # blocked (or off the grid), it would go nowhere, and the goal is walled in.
        if all(not (0 <= a < ni and 0 <= b < nj) or mask[a, b]
               for a, b in ((gi - 1, gj), (gi + 1, gj), (gi, gj - 1), (gi, gj + 1))):
            return np.full(self.shape, math.inf)
        window = None
        if near is not None:
            (ci, cj), k = self.cell(point), int(math.ceil(reach / self.resolution))
            window = (ci - k, ci + k + 1, cj - k, cj + k + 1)
        if marcher is not None:
            cost = marcher.march(self.speed(), mask, (gi, gj), self.resolution, self.origin,
                                 narrow, window, room, keep)
        else:
            cost = travel_time(self.speed(), mask, (gi, gj), self.resolution, narrow,
                               near=window, room=room, keep=keep)
        return cost

    def _planning_mask(self, goal: np.ndarray) -> tuple[np.ndarray, tuple[int, int]]:
        """The cells a plan to ``goal`` never enters (a new array), and the goal's cell.

        The grid grows to hold the goal first.
        """
        self.fit(np.asarray(goal).reshape(1, 2), self.inflation + self.resolution)
        gi, gj = self.cell(goal)
        if compiled.enabled():
            return compiled.planning_mask(self._counts[0], self.occupied, gi, gj,
                                          self._disc), (gi, gj)
        mask = self.blocked
        around = np.array([gi, gj]) + self._disc
        inside = np.all((around >= 0) & (around < np.array(self.shape)), axis=1)
        around = around[inside]
        mask[around[:, 0], around[:, 1]] = self.occupied[around[:, 0], around[:, 1]]
        mask[gi, gj] = False
        return mask, (gi, gj)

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
        is used as it is, without a copy).

        Returns:
            The centres of the cells passed, from the first (K, 2) [m], and the remaining
            distance to the goal from ``start`` [m]; None when nothing near ``start`` is
            reachable.
        """
        values = np.ma.filled(distance, np.inf)
        if compiled.enabled():
            found, remaining = compiled.way(
                np.ascontiguousarray(values, dtype=float), self.occupied, float(start[0]),
                float(start[1]),
                float(self.origin[0]), float(self.origin[1]), self.resolution, float(length))
            if not len(found):
                return None
            return self.origin + (found + 0.5) * self.resolution, float(remaining)
        here = self._nearest_reachable(values, self.cell(start))
        if here is None:
            return None
        remaining = float(values[here])
        travelled = float(np.linalg.norm(self.centre(here) - start))
        shape = np.array(self.shape)
        cells = [here]
        while travelled < length and values[here] > 0:
            around = np.array(here) + _NEIGHBOURS
            ok = np.all((around >= 0) & (around < shape), axis=1)
            around = around[ok]
            best = around[np.argmin(values[around[:, 0], around[:, 1]])]
            if values[best[0], best[1]] >= values[here]:
                break
            travelled += self.resolution * float(np.hypot(*(best - np.array(here))))
            here = (int(best[0]), int(best[1]))
            cells.append(here)
        return self.origin + (np.array(cells, dtype=float) + 0.5) * self.resolution, remaining

    def clear_line(self, start: np.ndarray, ends: np.ndarray, skip: float = 0.0,
                   band: int = 0) -> np.ndarray:
        """Whether the straight line from ``start`` to each of ``ends`` (K, 2) misses blocked cells.

        The first ``skip`` [m] of each line is not checked (the robot may stand in a margin).
        With ``band`` 1 or 2 (and comfort bands), the line must also keep out of the inner or
        outer comfort band.

        Returns:
            One flag per end, shape (K,).
        """
        ends = np.asarray(ends, dtype=float).reshape(-1, 2)
        band_counts = self.band_counts(band)
        if compiled.enabled():
            return compiled.clear_line(band_counts, float(start[0]), float(start[1]),
                                       np.ascontiguousarray(ends), float(self.origin[0]),
                                       float(self.origin[1]), self.resolution, float(skip))
        offsets = ends - start
        lengths = np.hypot(offsets[:, 0], offsets[:, 1])
        step = 0.5 * self.resolution
        count = int(math.ceil(float(lengths.max(initial=0.0)) / step)) + 1
        along = np.arange(count) * step
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = np.where(lengths[:, None] > 0, offsets / lengths[:, None], 0.0)
        samples = start + unit[:, None, :] * along[None, :, None]  # (K, S, 2)
        checked = (along[None, :] >= skip) & (along[None, :] <= lengths[:, None])
        cells = np.floor((samples - self.origin) / self.resolution).astype(int)
        inside = np.all((cells >= 0) & (cells < np.array(self.shape)), axis=2)
        cells = np.where(inside[..., None], cells, 0)
        hit = (band_counts[cells[..., 0], cells[..., 1]] > 0) & inside & checked
        return ~hit.any(axis=1)

    def _nearest_reachable(self, values: np.ndarray,
                           cell: tuple[int, int]) -> tuple[int, int] | None:
        """The nearest reachable cell (finite ``values``) in sight of ``cell``, within 2 m.

        Nearest by the square distance between cells, the first in row-major order among
        equals; in sight when no occupied cell lies on the line between their centres. A robot
        standing in a wall's margin, its own cell blocked, thus goes on from its side of the
        wall, never from a cell beyond it.
        """
        i, j = cell
        ni, nj = self.shape
        for radius in range(0, max(ni, nj)):
            lo_i, hi_i = max(i - radius, 0), min(i + radius + 1, ni)
            lo_j, hi_j = max(j - radius, 0), min(j + radius + 1, nj)
            if lo_i >= hi_i or lo_j >= hi_j:
                continue
            window = values[lo_i:hi_i, lo_j:hi_j]
            finite = np.isfinite(window).ravel()
            if finite.any():
                cost = self._ring_cost(window.shape, i - lo_i, j - lo_j).ravel()
                order = np.flatnonzero(finite)
                order = order[np.argsort(cost[order], kind="stable")]
                for flat in order:
                    a, b = lo_i + int(flat) // window.shape[1], lo_j + int(flat) % window.shape[1]
                    if (a, b) == (i, j) or self._in_sight(i, j, a, b):
                        return a, b
            if radius * self.resolution > 2.0:
                return None
        return None

    def _in_sight(self, i0: int, j0: int, i1: int, j1: int) -> bool:
        """Whether no occupied cell lies on the line between the centres of two cells.

        Sampled every half cell, the first cell's own excluded; cells off the grid are free.
        """
        di, dj = i1 - i0, j1 - j0
        count = int(math.ceil(2 * max(abs(di), abs(dj))))
        if count == 0:
            return True
        t = np.arange(1, count + 1) / count
        a = np.floor(i0 + 0.5 + t * di).astype(int)
        b = np.floor(j0 + 0.5 + t * dj).astype(int)
        ni, nj = self.shape
        inside = (a >= 0) & (a < ni) & (b >= 0) & (b < nj)
        return not self.occupied[a[inside], b[inside]].any()

    @staticmethod
    def _ring_cost(shape: tuple[int, int], ci: int, cj: int) -> np.ndarray:
        ii, jj = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
        return (ii - ci) ** 2 + (jj - cj) ** 2
