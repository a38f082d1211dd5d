"""How ``escape`` plans on its map: the navigation function it follows, marched as it needs.

:func:`plan` closes the spots a recovery closed for one plan (a cell, or a disc of cells where
the robot stalled again), marches (:func:`march`), and opens them again. The march costs
unknown space as :mod:`apf_mj.nav.unknown` learns it. :class:`WayGrowth` tells when the way
has grown so long that the map should try the gaps its cells shut.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from apf_mj.nav import grid_plan, grid_walks
from apf_mj.nav.escape_params import PLAN_KEEP, PLAN_NEAR, PLAN_ROOM
from apf_mj.nav.grid_cells import disc_offsets
from apf_mj.nav.marching import Marcher

if TYPE_CHECKING:
    from apf_mj.nav.mapping import OccupancyGrid


def closed_cells(grid: OccupancyGrid, spot: np.ndarray, reach: float) -> list[tuple[int, int]]:
    """The cells closed at ``spot`` (2,) [m] with ``reach`` [m], within the grid.

    Those whose centres lie within ``reach`` of the centre of the spot's cell (the disc the
    map grows its cells by, :func:`~apf_mj.nav.grid_cells.disc_offsets`): its own cell alone
    for a reach under a cell.
    """
    i, j = grid.cell(spot)
    (ni, nj), cells = grid.shape, disc_offsets(reach / grid.resolution) + (i, j)
    return [(int(a), int(b)) for a, b in cells if 0 <= a < ni and 0 <= b < nj]


def plan(grid: OccupancyGrid, position: np.ndarray, goal: np.ndarray,
         closed: list[tuple[np.ndarray, float]], marcher: Marcher, unknown: float,
         strict: bool = False) -> np.ndarray:
    """The navigation function [m] (inf where unreachable) from ``position`` to ``goal``.

    Args:
        grid: The map, grown to hold the position first.
        position: The robot (2,) [m].
        goal: The goal (2,) [m].
        closed: Spots (2,) [m], each with its reach [m]: the cells within the reach of each
            (:func:`closed_cells`) are taken as occupied for this plan only.
        marcher: Marches the grid's plans one after another (:func:`march`).
        unknown: Travel through unknown space costs this many times the open [-].
        strict: Whether a robot the map shows boxed in (:func:`boxed_in`) gets no way at
            all, rather than a way from the nearest reachable cell in sight of it: once it has
            stalled, a cell in sight beyond a gap the map shuts is where it stalled.

    Returns:
        The costs, read-only: the kernels are compiled for one kind of plan.
    """
    cells = {c for spot, reach in closed for c in closed_cells(grid, spot, reach)}
    saved = [(c, int(grid.evidence[c])) for c in sorted(cells)]
    for c, _ in saved:  # closed for this plan only
        grid.evidence[c] = 1
    changed = np.array([c for c, _ in saved], dtype=int).reshape(-1, 2)
    grid._settle(changed)
    # A door closed where the robot stalled again lies within reach of it: the march's
    # window would take the robot's cost from beyond the door, cost nothing on its side of
    # it, and the way, in sight of the robot once the door is open again, would start past
    # it. The whole march costs the way round.
    whole = any(reach > 0 for _, reach in closed)
    navigation = march(grid, position, goal, marcher, unknown, whole)
    if strict and boxed_in(grid, position, navigation):
        if not whole:  # the window may have missed the way round: all of it first
            navigation = march(grid, position, goal, marcher, unknown, True)
        if boxed_in(grid, position, navigation):
            navigation = np.full(navigation.shape, np.inf)
    navigation.flags.writeable = False
    for c, value in saved:
        grid.evidence[c] = value
    grid._settle(changed)
    return navigation


def boxed_in(grid: OccupancyGrid, position: np.ndarray, navigation: np.ndarray) -> bool:
    """Whether the map leaves no way from ``position`` (2,) [m]: ``navigation`` is inf there.

    At the robot's own cell if it is open; if it is blocked (the robot stands in a wall's
    margin), at every open cell within a cell beyond the map's inflation of it, its side of
    the wall. False where there is no such cell: nothing tells.
    """
    i, j = grid.cell(position)
    ni, nj = grid.shape
    if not (0 <= i < ni and 0 <= j < nj):
        return False
    if not grid.blocked[i, j]:
        return not navigation[i, j] < math.inf
    reach = grid.inflation + grid.resolution
    span = int(math.ceil(reach / grid.resolution))
    lo_i, hi_i, lo_j, hi_j = max(i - span, 0), min(i + span + 1, ni), max(j - span, 0), \
        min(j + span + 1, nj)
    centres_x = grid.origin[0] + (np.arange(lo_i, hi_i) + 0.5) * grid.resolution
    centres_y = grid.origin[1] + (np.arange(lo_j, hi_j) + 0.5) * grid.resolution
    near = np.hypot(centres_x[:, None] - position[0], centres_y[None, :] - position[1]) <= reach
    open_near = near & ~grid.blocked[lo_i:hi_i, lo_j:hi_j]
    return bool(open_near.any()) and not np.isfinite(
        navigation[lo_i:hi_i, lo_j:hi_j][open_near]).any()


def march(grid: OccupancyGrid, position: np.ndarray, goal: np.ndarray, marcher: Marcher,
          unknown: float = 1.0, whole: bool = False) -> np.ndarray:
    """The navigation function, marched only as far as the robot needs (all of it if ``whole``).

    Beyond the robot's cost the march keeps to the way there (cells whose cost and
    straight line to the robot are within :data:`.PLAN_ROOM` of it) and stops
    :data:`.PLAN_ROOM` beyond it; it takes over from the last plan the costs that the map's
    changes since have left standing (:class:`~apf_mj.nav.marching.Marcher`): far from the
    robot, the map seldom changes. Where that leaves the robot's own open cell unreached, the
    march goes on as far as it may. A map without comfort bands is marched whole, by
    scikit-fmm, with unknown space as open.
    """
    if grid.comfort <= 0:
        return np.ma.filled(grid.navigation(goal), np.inf)  # no bands: scikit-fmm, all of it
    if whole:
        return grid_plan.travel_costs(grid, goal, marcher=marcher, unknown=unknown)
    cost = grid_plan.travel_costs(grid, goal, near=(position, PLAN_NEAR), room=PLAN_ROOM,
                                  marcher=marcher, keep=PLAN_KEEP, unknown=unknown)
    i, j = grid.cell(position)
    if (0 <= i < grid.shape[0] and 0 <= j < grid.shape[1]
            and grid.inflated_counts[i, j] == 0 and not cost[i, j] < math.inf):
        # The cheapest cell near the robot lay across a thin wall, or the robot's own cell
        # far dearer than it: the whole march, going on from this one.
        cost = grid_plan.travel_costs(grid, goal, marcher=marcher, unknown=unknown)
    return cost


def way_blocked(grid: OccupancyGrid, navigation: np.ndarray | None, position: np.ndarray,
                ahead: float) -> bool:
    """Whether the way down ``navigation`` from ``position`` crosses a cell blocked since.

    Within ``ahead`` [m] of the way; False with no plan.
    """
    if navigation is None:
        return False
    here = grid.cell(position)
    return bool(grid_walks.way_blocked(grid.arrays, navigation, here[0], here[1], ahead))


@dataclass
class WayGrowth:
    """Whether the way to the goal has grown far past the shortest it was.

    In a maze whose only way on is a gap about as wide as the robot, the cells shut the gap
    and the plan leads into one dead end after another: each step of the way it finds is
    longer than the last, and the map never shows "no way" while unknown space is left.

    Attributes:
        factor: The way grows past this many times the least it was [-]; 0 never.
        extra: ...and by at least this much [m].
        least: The least way seen so far [m].
    """

    factor: float
    extra: float
    least: float = math.inf

    def grew(self, way: float) -> bool:
        """Record the ``way`` [m] from here; whether it has grown as the attributes say."""
        if way < self.least:
            self.least = way
            return False
        return self.factor > 0 and way > self.factor * self.least and way - self.least > self.extra
