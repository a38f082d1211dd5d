"""escape's update while it follows its plan: the carrot, the steering, both in one call.

The scan goes into the map in that call too.
:class:`~apf_mj.nav.escape.EscapeController` calls :func:`escape_tick` at each update that
follows a plan made for the grid as it is, and takes over in Python where the kernel answers
that a plan is due, that the plan shows no way, or that the grid must grow for the scan.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from apf_mj.nav.controller import KnownPoints, SteerSettings, steer
from apf_mj.nav.gaps import tightest_gap
from apf_mj.nav.grid_cells import GridArrays, cell_of
from apf_mj.nav.grid_scan import scan_into_map
from apf_mj.nav.grid_walks import clear_line, known_points, nearest_occupied, way, way_blocked
from apf_mj.nav.jit import bound, kernel
from apf_mj.nav.perception import GROW_FLOOR, View, grow_points
from apf_mj.nav.wall_fill import wall_discs


class Sight(NamedTuple):
    """What the steering takes of the map around the robot.

    Attributes:
        walls: Mapped walls within this of the robot brake it [m].
        sectors: ...looked for in this many directions.
        map_reach: Mapped points within this reach the safety layer [m].
        map_slack: A mapped point behind the robot that this scan did not hit again stands
            for a disc of this radius [m].
        extra: More points the safety layer keeps the outline from, (K, 2) [m]: the hits
            of movers, kept out of the map, and where movers will be
            (:mod:`apf_mj.nav.moving`); none by default.
        extra_slack: Their radii, (K,) [m].
        field_of_view: Where the rays look (:class:`~apf_mj.nav.perception.View`): a mapped
            point whose cell reaches behind them is a disc too.
    """

    walls: float
    sectors: int
    map_reach: float
    map_slack: float
    extra: np.ndarray = np.zeros((0, 2))
    extra_slack: np.ndarray = np.zeros(0)
    field_of_view: View = View()


class Scan(NamedTuple):
    """One scan, as :func:`~apf_mj.nav.grid_scan.scan_into_map` takes it into the map.

    Attributes:
        hits: Every ray's hit point, NaN for none (N, 2) [m]: what the safety layer keeps
            the outline from.
        labels: The walls to guess between hits (:func:`~apf_mj.nav.mapping.wall_labels`).
        guess: Whether walls are guessed.
        carve_from: The first ray that carves free space...
        carve_every: ...and every how many after it (0: none).
        widest: No gap wider than this is guessed shut [m].
        marks: The points the map takes for the hits (N, 2) [m]: ``hits`` itself for exact
            readings (:mod:`apf_mj.nav.ray_filter`).
        sigma: The range noise the map clears after, 0 for none
            (:func:`~apf_mj.nav.grid_scan.clear_noise`) [m].
        bias: Under noise, how far each hit may lie beyond the surface it stands for (N,)
            [m]: a ray's mean at a convex corner (:attr:`~apf_mj.nav.ray_filter.RayFilter.bias`);
            empty for exact readings.
    """

    hits: np.ndarray
    labels: np.ndarray
    guess: bool
    carve_from: int
    carve_every: int
    widest: float
    marks: np.ndarray
    sigma: float
    bias: np.ndarray


class Replan(NamedTuple):
    """When a plan is due, and how far ahead the carrot is.

    Attributes:
        unplanned: The grid's version less the plan's, before this scan.
        since: Time since the plan [s].
        replan_period: A changed map is planned again this long after the plan [s]...
        min_replan: ...or this long after, where the way ahead is blocked [s]...
        check_ahead: ...within this far down it [m].
        lookahead: The carrot is this far down the way [m]...
        straightness: ...or the goal, within it, where the way there is at most this times
            the straight line [-].
        gap_reach: A gap on the way with mapped surfaces this near on both sides moves the
            carrot to its middle (:func:`carrot`); 0 does not [m].
    """

    unplanned: int
    since: float
    replan_period: float
    min_replan: float
    check_ahead: float
    lookahead: float
    straightness: float
    gap_reach: float


class Motion(NamedTuple):
    """The robot and its goal at this update.

    Attributes:
        x: Position x [m].
        y: Position y [m].
        yaw: Heading [rad].
        gx: Goal x [m].
        gy: Goal y [m].
        left: The last left wheel speed [rad/s].
        right: The last right wheel speed [rad/s].
        radius: The robot's radius, for the carrot's room [m].
        dt: Time since the last update [s].
    """

    x: float
    y: float
    yaw: float
    gx: float
    gy: float
    left: float
    right: float
    radius: float
    dt: float


@kernel
def carrot(grid: GridArrays, values: np.ndarray, x: float, y: float, gx: float, gy: float,
           lookahead: float, skip: float, straightness: float, gap_reach: float,
           hits: np.ndarray) -> tuple[bool, float, float, float]:
    """``EscapeController._carrot`` once the plan is made: the carrot down the way.

    :func:`~apf_mj.nav.grid_walks.way` from ``(x, y)`` [m] for ``lookahead`` [m] down the
    filled navigation function ``values``; the carrot is the way's fourth cell, or its farthest
    cell past the first in plain sight (:func:`~apf_mj.nav.grid_walks.clear_line` from
    ``skip`` [m] out) of the inner comfort band, else of the blocked cells. The carrot is the
    goal ``(gx, gy)`` itself within ``lookahead`` where the way there is about as short as the
    straight line (at most ``straightness`` times it, and a cell): where it is longer, there
    is something in between (a post between the robot and a goal behind it), and the way leads
    round it.

    Where the way passes a gap with mapped surfaces within ``gap_reach`` [m] of it on both
    sides (:func:`~apf_mj.nav.gaps.tightest_gap`, from the map and this scan's ``hits``
    (N, 2) [m]; 0 looks for none), the carrot is the gap's middle where the gap lies up to the
    carrot and farther than ``gap_reach`` from ``(x, y)``; else (near it, or where the way to
    it is not in plain sight yet) the carrot moved across the way as the gap's cell centre
    was moved to the middle: a robot steered at cell centres passes such a gap up to half a
    cell off its middle.

    Returns:
        Whether a way was found (with a finite remaining distance), the carrot [m] and the
        remaining distance to the goal [m].
    """
    cells, remaining = way(grid, values, x, y, lookahead)
    origin_x, origin_y, resolution = grid.origin_x, grid.origin_y, grid.resolution
    k = len(cells)
    if k == 0 or not math.isfinite(remaining):
        return False, math.nan, math.nan, remaining
    points = np.empty((k, 2))
    for e in range(k):
        points[e, 0] = origin_x + (cells[e, 0] + 0.5) * resolution
        points[e, 1] = origin_y + (cells[e, 1] + 0.5) * resolution
    pick = min(k - 1, 3)
    for band in range(2):
        clear = clear_line(grid, 1 if band == 0 else 0, x, y, points, skip)
        last = -1
        for e in range(k):
            if clear[e]:
                last = e
        if last > 0:
            pick = last
            break
    cx, cy = points[pick, 0], points[pick, 1]
    if gap_reach > 0:
        at, mx, my = tightest_gap(grid, points, k - 1, gap_reach, hits)
        if at >= 0:
            if at <= pick and math.hypot(mx - x, my - y) > gap_reach:
                cx, cy = mx, my
            else:
                cx, cy = cx + mx - points[at, 0], cy + my - points[at, 1]
    dx, dy = gx - x, gy - y
    distance = math.sqrt(dx * dx + dy * dy)
    if distance <= lookahead and remaining <= straightness * distance + resolution:
        cx, cy = gx, gy
    return True, cx, cy, remaining


@kernel
def escape_steer(settings: SteerSettings, grid: GridArrays, position: np.ndarray,
                 yaw: np.ndarray, target: np.ndarray, goal: np.ndarray, hits: np.ndarray,
                 bias: np.ndarray, sight: Sight, previous: np.ndarray, dt: float
                 ) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The rest of an escape's update toward ``target`` (2,) [m], in one call.

    What ``EscapeController`` does in Python once it follows its plan, in the same order on
    the same values: the unit pull toward ``target`` (``_toward``), the mapped walls of
    ``sight`` grown by the outline (``_near_walls``:
    :func:`~apf_mj.nav.grid_walks.nearest_occupied`,
    :func:`~apf_mj.nav.perception.grow_points`), the finite ``hits``, each a disc of its
    ``bias`` (:class:`Scan`) where one is given, and the mapped points near
    (:func:`~apf_mj.nav.grid_walks.known_points`), and :func:`~apf_mj.nav.controller.steer`.
    ``position`` and ``goal`` are (1, 2), ``yaw`` (1,), ``previous`` (1, 2) [rad/s];
    ``settings`` the controller's steering settings.

    Returns:
        The pull (x, y), the twist ``v``, ``omega`` (1,) each, the wheel speeds (1, 2)
        [rad/s] and the grown walls (M, 2) [m].
    """
    x, y = position[0, 0], position[0, 1]
    px, py = target[0] - x, target[1] - y
    length = math.sqrt(px * px + py * py)
    if length < 1e-9:
        px, py = goal[0, 0] - x, goal[0, 1] - y
        length = max(math.sqrt(px * px + py * py), 1e-9)
    ax, ay = px / length, py / length
    force = np.empty((1, 2))
    force[0, 0], force[0, 1] = ax + 0.0, ay + 0.0  # the field's total: the pull, no push
    remembered = nearest_occupied(grid, x, y, sight.walls, sight.sectors)
    grown = grow_points(remembered, position, yaw, settings.outline, GROW_FLOOR)
    walls, own = wall_discs(hits, bias if len(bias) else np.zeros(len(hits)), settings.outline)
    known, slack = known_points(grid, x, y, sight.map_reach, math.cos(yaw[0]), math.sin(yaw[0]),
                                walls, sight.map_slack, sight.field_of_view)
    slack[:len(walls)] = own
    if len(sight.extra):
        known = np.concatenate((known, sight.extra))
        slack = np.concatenate((slack, sight.extra_slack))
    v, omega, out = steer(force, position, yaw, goal, grown, np.zeros(len(grown), dtype=np.intp),
                          KnownPoints(known, np.zeros(len(known), dtype=np.intp), slack),
                          previous, dt, settings)
    return ax, ay, v, omega, out, grown


TICK_MAPPED, TICK_DONE, TICK_GROW = 1, 0, -1
""":func:`escape_tick`'s answers: the scan is in the map and the rest is Python's (a plan is
due, or the plan shows no way); the whole update is done; nothing is done (the scan is
Python's to take, as :func:`~apf_mj.nav.grid_scan.scan_into_map` answers -1: the grid must grow
for it first)."""


@kernel
def escape_tick(grid: GridArrays, scan: Scan, values: np.ndarray, replan: Replan,
                settings: SteerSettings, sight: Sight, motion: Motion
                ) -> tuple[int, int, float, float, float, float, float, float, float, float,
                           np.ndarray]:
    """An escape's whole update while it follows its plan, in one call.

    What ``EscapeController`` does one call at a time, in the same order on the same values:
    the ``scan`` into the map ``grid`` (:func:`~apf_mj.nav.grid_scan.scan_into_map`; the rays
    stop ``2 * resolution`` short); whether a plan is due (:class:`Replan`; the way ahead down
    the navigation function ``values`` checked by :func:`~apf_mj.nav.grid_walks.way_blocked`);
    the carrot (:func:`carrot`); and :func:`escape_steer` toward it; the robot as ``motion``
    says.

    Returns:
        The answer (:data:`TICK_DONE`, :data:`TICK_MAPPED` or :data:`TICK_GROW`), the map's
        changes, the carrot [m] and the pull (x, y), the twist ``v`` [m/s], ``omega``
        [rad/s], the wheel speeds [rad/s] and the grown walls (M, 2) [m]; past the changes,
        meaningful only with :data:`TICK_DONE`.
    """
    nan = math.nan
    x, y, hits, marks = motion.x, motion.y, scan.hits, scan.marks
    carved = marks[scan.carve_from::scan.carve_every] if scan.carve_every > 0 else marks[:0]
    changes = scan_into_map(grid, x, y, carved, 2.0 * grid.resolution, marks, scan.labels,
                            scan.guess, scan.widest, scan.sigma)
    if changes < 0:
        return TICK_GROW, 0, nan, nan, nan, nan, nan, nan, nan, nan, np.zeros((0, 2))
    changed = replan.unplanned + changes != 0
    i, j = cell_of(grid, x, y)
    since = replan.since
    if changed and (since >= replan.replan_period or (
            since >= replan.min_replan and way_blocked(grid, values, i, j, replan.check_ahead))):
        return TICK_MAPPED, changes, nan, nan, nan, nan, nan, nan, nan, nan, np.zeros((0, 2))
    gx, gy = motion.gx, motion.gy
    found, cx, cy, _ = carrot(grid, values, x, y, gx, gy, replan.lookahead, motion.radius,
                              replan.straightness, replan.gap_reach, marks)
    if not found:
        return TICK_MAPPED, changes, nan, nan, nan, nan, nan, nan, nan, nan, np.zeros((0, 2))
    target, position, goal = np.empty(2), np.empty((1, 2)), np.empty((1, 2))
    target[0], target[1] = cx, cy
    position[0, 0], position[0, 1] = x, y
    goal[0, 0], goal[0, 1] = gx, gy
    heading, previous = np.empty(1), np.empty((1, 2))
    heading[0], previous[0, 0], previous[0, 1] = motion.yaw, motion.left, motion.right
    ax, ay, v, omega, wheels, walls = escape_steer(settings, grid, position, heading, target,
                                                   goal, hits, scan.bias, sight, previous,
                                                   motion.dt)
    return TICK_DONE, changes, cx, cy, ax, ay, v[0], omega[0], wheels[0, 0], wheels[0, 1], walls


_bound_tick: list[Callable[..., Any]] = []


def tick(grid: GridArrays, scan: Scan, values: np.ndarray, replan: Replan,
         settings: SteerSettings, sight: Sight, motion: Motion
         ) -> tuple[int, int, float, float, float, float, float, float, float, float, np.ndarray]:
    """:func:`escape_tick`, without numba's dispatch at each call (:func:`~apf_mj.nav.jit.bound`).

    Working out the types of seven named tuples costs more than a tenth of the update. The
    controller builds them with the same types at every update (floats, ints and bools by
    cast, the arrays contiguous, of fixed dtypes), so the kernel is bound to the first call's
    types once per process.
    """
    arguments = (grid, scan, values, replan, settings, sight, motion)
    if not _bound_tick:
        _bound_tick.append(bound(escape_tick, *arguments))
    return _bound_tick[0](*arguments)
