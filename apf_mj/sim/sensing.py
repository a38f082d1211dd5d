"""What the robot senses in MuJoCo: its rangefinder ring, or the exact geometry (oracle).

Both give the controller the same thing: one nearest point per obstacle, in the world frame.
:class:`Clearance` also gives the exact distance from the robot's footprint to every obstacle,
which the run loop uses to score clearance and which the oracle perception reuses.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import mujoco
import numpy as np

from apf_mj.model.robot import Robot, reach_beyond_footprint
from apf_mj.model.world import Obstacle, Scenario
from apf_mj.nav.jit import bound, kernel
from apf_mj.nav.perception import (
    GroupingParams,
    Percept,
    group_scans,
    label_scans,
    nearest_per_scan_group,
)


class Perception(Protocol):
    """Anything that turns the simulation state into obstacle points."""

    def sense(self, data: mujoco.MjData) -> Percept:
        """Sense the obstacles around the robot now."""
        ...


def read_ranges(robot: Robot, data: mujoco.MjData) -> np.ndarray:
    """The rangefinder readings sorted by bearing, with "nothing hit" as ``inf`` [m].

    MuJoCo reports -1 when a ray hits nothing and the cutoff when the hit lies beyond it.
    """
    return ranges_of(data.sensordata[robot.ray_adr], robot.ray_cutoff)


def ranges_of(raw: np.ndarray, cutoff: np.ndarray) -> np.ndarray:
    """Rangefinder readings ``raw`` [m] with "nothing hit" (-1, or the ``cutoff``) as ``inf``."""
    return np.where((raw < 0) | (raw >= cutoff), np.inf, raw)


@dataclass
class RangefinderPerception:
    """Obstacles from the rangefinder ring: hits grouped into obstacles, nearest point of each.

    The ray origins and directions are those of the sensor sites at the instant the sensors
    were evaluated.
    """

    robot: Robot
    grouping: GroupingParams = field(default_factory=GroupingParams)
    _views: dict[int, tuple[mujoco.MjData, np.ndarray, np.ndarray, np.ndarray]] = field(
        default_factory=dict, init=False, repr=False, compare=False)
    _read: Callable[..., Any] | None = field(default=None, init=False, repr=False,
                                             compare=False)
    """:func:`read_scan`, bound to this perception's argument types at its first scan
    (:func:`~apf_mj.nav.jit.bound`): every scan gives it arrays of the same dtypes and
    layouts."""
    _label: Callable[..., Any] | None = field(default=None, init=False, repr=False,
                                              compare=False)
    """:func:`~apf_mj.nav.perception.label_scans`, bound so at the first :meth:`sense`."""

    def _arrays(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``data``'s sensor readings and site frames, as views made once per ``data``.

        The views share ``data``'s memory, so they show every later state; holding ``data``
        keeps its id from being reused.
        """
        views = self._views.get(id(data))
        if views is None or views[0] is not data:
            if len(self._views) >= 256:  # a long-lived perception of many runs' data
                self._views.clear()
            views = data, data.sensordata, data.site_xpos, data.site_xmat
            self._views[id(data)] = views
        return views[1], views[2], views[3]

    def scan(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Ranges by bearing (N,) [m], ``inf`` for no hit; hit points (N, 2) [m], NaN if none."""
        robot = self.robot
        sensordata, site_xpos, site_xmat = self._arrays(data)
        arguments = (sensordata, robot.ray_adr, robot.ray_cutoff, site_xpos, site_xmat,
                     robot.ray_sites)
        if self._read is None:
            self._read = bound(read_scan, *arguments)
        return self._read(*arguments)

    def sense(self, data: mujoco.MjData) -> Percept:
        """Group the current scan into obstacles."""
        ranges, points = self.scan(data)
        grouping, robot = self.grouping, self.robot
        arguments = (ranges.reshape(1, -1), points.reshape(1, -1, 2), robot.ray_spacing,
                     robot.ray_circular, grouping.gap_factor, grouping.min_gap)
        if self._label is None:
            self._label = bound(label_scans, *arguments)
        labels, _, nearest = self._label(*arguments)
        return Percept(points[nearest], ranges, labels[0], points)

    def scan_many(self, datas: Sequence[mujoco.MjData]) -> Scans:
        """The scans of many runs of this robot, grouped into obstacles in one go."""
        scans = [self.scan(data) for data in datas]
        ranges = np.stack([r for r, _ in scans])
        points = np.stack([p for _, p in scans])
        labels = group_scans(ranges, points, self.robot.ray_spacing, self.robot.ray_circular,
                             self.grouping)
        return Scans(ranges, points, labels, nearest_per_scan_group(ranges, labels))


class Scans(NamedTuple):
    """The scans of ``B`` runs of one robot, grouped.

    Attributes:
        ranges: Ranges by bearing, shape (B, N) [m].
        hits: Hit points, shape (B, N, 2) [m].
        labels: Obstacle label of every ray, shape (B, N).
        nearest: The run and the ray of each obstacle's nearest hit, each shape (K,).
    """

    ranges: np.ndarray
    hits: np.ndarray
    labels: np.ndarray
    nearest: tuple[np.ndarray, np.ndarray]

    @property
    def obstacles(self) -> tuple[np.ndarray, np.ndarray]:
        """Every run's obstacle points, shape (K, 2) [m], and the run of each, shape (K,)."""
        run, ray = self.nearest
        return self.hits[run, ray], run

    def percept(self, j: int) -> Percept:
        """What run ``j`` sensed, as :meth:`RangefinderPerception.sense` gives it."""
        run, ray = self.nearest
        return Percept(self.hits[j, ray[run == j]], self.ranges[j], self.labels[j], self.hits[j])


class ObstacleBounds(NamedTuple):
    """The obstacles' shapes as :func:`lower_bounds` takes them, K obstacles.

    Attributes:
        pos: Centres in the world, shape (K, 3) [m].
        rot: Rotations to the world, shape (K, 3, 3).
        box_centre: Centre of each bounding box in its geom's frame, shape (K, 3) [m].
        box_half: Half-extents of each bounding box, shape (K, 3) [m]; for a cylinder its
            radius, radius and half-height.
        rbound: Radius of each bounding sphere about ``pos``, shape (K,) [m].
        cylinder: Which obstacles are cylinders, shape (K,).
    """

    pos: np.ndarray
    rot: np.ndarray
    box_centre: np.ndarray
    box_half: np.ndarray
    rbound: np.ndarray
    cylinder: np.ndarray

    @classmethod
    def of(cls, model: mujoco.MjModel, obstacles: Sequence[Obstacle]) -> ObstacleBounds:
        """The bounds of ``obstacles`` in ``model``."""
        k = len(obstacles)
        return cls(
            np.array([o.pos for o in obstacles], dtype=float).reshape(k, 3),
            np.array([o.rot for o in obstacles], dtype=float).reshape(k, 3, 3),
            np.array([o.aabb[:3] for o in obstacles], dtype=float).reshape(k, 3),
            np.array([o.aabb[3:] for o in obstacles], dtype=float).reshape(k, 3),
            np.array([model.geom_rbound[o.geom] for o in obstacles], dtype=float),
            np.array([o.kind == "cylinder" for o in obstacles], dtype=bool),
        )


class Clearance:
    """Exact distances from the robot's footprint to the obstacles, by ``mj_geomDistance``.

    Obstacles are taken nearest first by a lower bound of their distance
    (:func:`lower_bounds`) until the bound passes the nearest distance found, so a query
    costs about one distance evaluation per obstacle about as near as the nearest.
    """

    def __init__(self, scenario: Scenario) -> None:
        """Prepare for the obstacles of ``scenario``."""
        model = scenario.model
        self._model = model
        self._footprint = scenario.robot.footprint
        self._geoms = scenario.obstacle_geoms
        self._ids = self._geoms.tolist()
        self._shapes = ObstacleBounds.of(model, scenario.obstacles)
        self._reach = float(model.geom_rbound[self._footprint])
        self._lower = np.empty(len(self._geoms))
        self._fromto = np.zeros(6)
        self._views: tuple[mujoco.MjData, np.ndarray] | None = None

    def _centre(self, data: mujoco.MjData) -> np.ndarray:
        """The footprint's centre in ``data`` (3,) [m], a view made once per ``data``."""
        views = self._views
        if views is None or views[0] is not data:
            views = self._views = data, data.geom_xpos[self._footprint]
        return views[1]

    def _bounds(self, data: mujoco.MjData) -> tuple[np.ndarray, int]:
        """The obstacles' lower bounds [m], unsorted, and the first of the least one's index."""
        lower = self._lower
        return lower, lower_bounds(self._centre(data), *self._shapes, self._reach, lower)

    def _order(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The obstacles nearest first by their lower bounds, and the bounds [m]."""
        lower, _ = self._bounds(data)
        return np.argsort(lower, kind="stable"), lower

    def within(self, data: mujoco.MjData, limit: float) -> tuple[np.ndarray, np.ndarray]:
        """Obstacles closer than ``limit`` [m] to the footprint.

        Returns:
            Their distances [m], shape (K,), and their nearest points in the world, shape (K, 2).
        """
        if len(self._geoms) == 0:
            return np.zeros(0), np.zeros((0, 2))
        _, lower = self._order(data)
        distances, points = [], []
        for i in np.flatnonzero(lower < limit):
            dist = mujoco.mj_geomDistance(
                self._model, data, self._footprint, int(self._geoms[i]), limit, self._fromto
            )
            if dist < limit:
                distances.append(dist)
                points.append(self._fromto[3:5].copy())
        return np.array(distances), np.array(points).reshape(-1, 2)

    def nearest(self, data: mujoco.MjData, limit: float = np.inf) -> float:
        """Distance from the footprint to the nearest obstacle [m]; ``limit`` if none is closer."""
        if len(self._geoms) == 0:
            return limit
        order, lower = self._order(data)
        return self.nearest_in_order(data, order, lower, limit)

    def nearest_below(self, data: mujoco.MjData, past: float) -> float:
        """:meth:`nearest` where it may be below ``past`` [m]; else a lower bound of it.

        The nearest obstacle's lower bound is returned as it is when it is ``past`` or beyond:
        a caller that only asks whether the distance is below ``past`` (a new least clearance,
        the loop's guard) learns the same from it, without sorting the bounds or calling
        ``mj_geomDistance``.
        """
        if len(self._geoms) == 0:
            return math.inf
        lower, least = self._bounds(data)
        return self.nearest_from_bounds(data, lower, float(lower[least]), past)

    def nearest_from_bounds(self, data: mujoco.MjData, lower: np.ndarray, bound: float,
                            past: float = math.inf) -> float:
        """:meth:`nearest_below`, given the obstacles' lower bounds [m] and the least of them.

        ``lower`` as :func:`lower_bounds` leaves it for the footprint in ``data``, ``bound``
        its least entry [m] (``inf`` for no obstacles). With ``past`` left out,
        :meth:`nearest`: the exact distance.
        """
        if bound >= past:  # the bounds, unsorted, are all it takes (inf: no obstacles)
            return bound
        return self.nearest_in_order(data, lower.argsort(kind="stable"), lower)

    @property
    def shapes(self) -> ObstacleBounds:
        """The obstacles' bounds, as :func:`lower_bounds` takes them."""
        return self._shapes

    @property
    def reach(self) -> float:
        """How far the footprint reaches from its centre [m]."""
        return self._reach

    def nearest_in_order(self, data: mujoco.MjData, order: np.ndarray, lower: np.ndarray,
                         limit: float = np.inf) -> float:
        """:meth:`nearest`, given the obstacles' lower bounds [m] and the order they sort in.

        The obstacles are tried in ``order`` until a bound is past the nearest found.
        """
        model, footprint, geoms, fromto = self._model, self._footprint, self._ids, self._fromto
        best = limit
        for i in order:  # a few steps: the loop ends at the first bound past the nearest
            if lower[i] >= best:
                break
            cap = best if best < math.inf else 1e6
            dist = mujoco.mj_geomDistance(model, data, footprint, geoms[i], cap, fromto)
            if dist < best:
                best = dist
        return float(best)


@dataclass
class OraclePerception:
    """Obstacles from the known geometry: the exact nearest point of every obstacle in reach.

    For comparison and debugging; a real robot could not do this.

    Attributes:
        clearance: Distance queries on the scenario's obstacles.
        reach: Obstacles farther than this from the footprint are ignored [m].
    """

    clearance: Clearance
    reach: float

    def sense(self, data: mujoco.MjData) -> Percept:
        """The nearest points of the obstacles within reach."""
        _, points = self.clearance.within(data, self.reach)
        return Percept(points, np.zeros(0), np.zeros(0, dtype=int), points)


@kernel
def read_scan(sensordata: np.ndarray, adr: np.ndarray, cutoff: np.ndarray, site_xpos: np.ndarray,
         site_xmat: np.ndarray, sites: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ranges (N,) [m], ``inf`` for no hit, and hit points (N, 2) [m], NaN for none.

    Reads the rangefinders at ``adr`` of ``sensordata`` (-1 or at least the ray's ``cutoff``
    [m]: nothing hit) and the ray sites' frames (``site_xpos`` [m], ``site_xmat``: a ray runs
    along its site's z axis), ``sites`` the rays' sites by bearing.
    """
    n = len(adr)
    ranges = np.empty(n)
    points = np.empty((n, 2))
    for i in range(n):
        raw = sensordata[adr[i]]
        r = np.inf if (raw < 0 or raw >= cutoff[i]) else raw
        ranges[i] = r
        if r == np.inf:
            points[i, 0] = np.nan
            points[i, 1] = np.nan
            continue
        site = sites[i]
        dx, dy = site_xmat[site, 2], site_xmat[site, 5]
        norm = np.sqrt(dx * dx + dy * dy)
        points[i, 0] = site_xpos[site, 0] + dx / norm * r
        points[i, 1] = site_xpos[site, 1] + dy / norm * r
    return ranges, points


# --- fields -----------------------------------------------------------------------------


@kernel
def lower_bounds(centre: np.ndarray, pos: np.ndarray, rot: np.ndarray, box_centre: np.ndarray,
                 box_half: np.ndarray, rbound: np.ndarray, cylinder: np.ndarray, reach: float,
                 lower: np.ndarray) -> int:
    """Lower bounds of the obstacles' distances from a geom at ``centre``; the least one's index.

    The geom lies within ``reach`` [m] of ``centre`` (3,) [m], so its distance to an obstacle
    is at least the distance from ``centre`` to the obstacle's bounding box (a cylinder: to
    the cylinder itself) or to its bounding sphere, whichever is larger, less ``reach``. Along
    a wall the box is exact where a sphere is half the wall's length too close. It bounds the
    gap between geoms apart; of geoms that overlap it says only that they may (a bound <= 0).
    The obstacles are :class:`ObstacleBounds`' arrays. Writes the bounds into ``lower`` (K,)
    [m]; returns the first obstacle of the least bound, -1 when there are none.
    """
    cx, cy, cz = centre[0], centre[1], centre[2]
    least = -1
    for k in range(len(pos)):
        ox, oy, oz = cx - pos[k, 0], cy - pos[k, 1], cz - pos[k, 2]
        lx = ox * rot[k, 0, 0] + oy * rot[k, 1, 0] + oz * rot[k, 2, 0]
        ly = ox * rot[k, 0, 1] + oy * rot[k, 1, 1] + oz * rot[k, 2, 1]
        lz = ox * rot[k, 0, 2] + oy * rot[k, 1, 2] + oz * rot[k, 2, 2]
        bx = max(abs(lx - box_centre[k, 0]) - box_half[k, 0], 0.0)
        by = max(abs(ly - box_centre[k, 1]) - box_half[k, 1], 0.0)
        bz = max(abs(lz - box_centre[k, 2]) - box_half[k, 2], 0.0)
        bound = max(math.sqrt(bx * bx + by * by + bz * bz),
                    math.sqrt(ox * ox + oy * oy + oz * oz) - rbound[k])
        if cylinder[k]:
            radial = max(math.sqrt(lx * lx + ly * ly) - box_half[k, 0], 0.0)
            axial = max(abs(lz) - box_half[k, 2], 0.0)
            bound = max(bound, math.sqrt(radial * radial + axial * axial))
        lower[k] = bound - reach
        if least < 0 or lower[k] < lower[least]:
            least = k
    return least


GUARD_SLACK = 0.05
"""The least room [m] the guard leaves for parts of the robot beyond its footprint."""


def guard_distance(scenario: Scenario, dt: float, data: mujoco.MjData) -> float:
    """A clearance beyond which the robot cannot touch anything within one period of ``dt`` [m].

    No point of a differential drive moves faster than a wheel at its limit, times
    ``1 + 2 r / track`` for a point ``r`` from the centre; the bound is doubled. On top, the
    room for what can touch beyond the footprint the clearance is measured from: the robot's
    parts that reach past it (:func:`~apf_mj.model.robot.reach_beyond_footprint`, in
    ``data``'s pose) and the geoms' contact margins, at least :data:`GUARD_SLACK`.
    """
    robot = scenario.robot
    beyond = reach_beyond_footprint(scenario.model, robot, data)
    margins = (float(scenario.model.geom_margin[robot.geoms].max(initial=0.0))
               + float(scenario.model.geom_margin[list(scenario.obstacle_geoms)].max(
                   initial=0.0)))
    drive = robot.drive
    fastest = drive.max_speed * (1.0 + 2.0 * (robot.radius + beyond) / drive.track_width)
    return 2.0 * fastest * dt + max(GUARD_SLACK, beyond + margins)
