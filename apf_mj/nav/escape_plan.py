"""How ``escape`` plans on its map: the navigation function it follows, marched as it needs.

:func:`plan` closes the spots a recovery closed for one plan, marches (:func:`march`), and
opens them again. The march costs unknown space as :mod:`apf_mj.nav.unknown` learns it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from apf_mj.nav import grid_plan
from apf_mj.nav.escape_params import PLAN_KEEP, PLAN_NEAR, PLAN_ROOM
from apf_mj.nav.marching import Marcher

if TYPE_CHECKING:
    from apf_mj.nav.mapping import OccupancyGrid


def plan(grid: OccupancyGrid, position: np.ndarray, goal: np.ndarray,
         closed: list[np.ndarray], marcher: Marcher, unknown: float) -> np.ndarray:
    """The navigation function [m] (inf where unreachable) from ``position`` to ``goal``.

    Args:
        grid: The map, grown to hold the position first.
        position: The robot (2,) [m].
        goal: The goal (2,) [m].
        closed: Spots (2,) [m] whose cells are taken as occupied for this plan only.
        marcher: Marches the grid's plans one after another (:func:`march`).
        unknown: Travel through unknown space costs this many times the open [-].

    Returns:
        The costs, read-only: the kernels are compiled for one kind of plan.
    """
    cells = [grid.cell(spot) for spot in closed]
    saved = [(c, int(grid.evidence[c])) for c in cells
             if 0 <= c[0] < grid.shape[0] and 0 <= c[1] < grid.shape[1]]
    for c, _ in saved:  # closed for this plan only
        grid.evidence[c] = 1
    changed = np.array([c for c, _ in saved], dtype=int).reshape(-1, 2)
    grid._settle(changed)
    navigation = march(grid, position, goal, marcher, unknown)
    navigation.flags.writeable = False
    for c, value in saved:
        grid.evidence[c] = value
    grid._settle(changed)
    return navigation


def march(grid: OccupancyGrid, position: np.ndarray, goal: np.ndarray, marcher: Marcher,
          unknown: float = 1.0) -> np.ndarray:
    """The navigation function, marched only as far as the robot needs.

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
    cost = grid_plan.travel_costs(grid, goal, near=(position, PLAN_NEAR), room=PLAN_ROOM,
                                  marcher=marcher, keep=PLAN_KEEP, unknown=unknown)
    i, j = grid.cell(position)
    if (0 <= i < grid.shape[0] and 0 <= j < grid.shape[1]
            and grid.inflated_counts[i, j] == 0 and not cost[i, j] < math.inf):
        # The cheapest cell near the robot lay across a thin wall, or the robot's own cell
        # far dearer than it: the whole march, going on from this one.
        cost = grid_plan.travel_costs(grid, goal, marcher=marcher, unknown=unknown)
    return cost
