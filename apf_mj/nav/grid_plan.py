"""The occupancy grid's navigation function: the travel cost to the goal from every cell.

A plan marches (:mod:`apf_mj.nav.marching`) from the goal's cell through every cell but the
blocked ones (:func:`planning_mask`), slower in the grid's comfort bands (:func:`speeds`): so
the cheapest way keeps its distance from obstacles where there is room. A grid without comfort
bands marches with scikit-fmm.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import skfmm

from apf_mj.errors import ParameterError
from apf_mj.nav.grid_cells import GridArrays
from apf_mj.nav.jit import kernel
from apf_mj.nav.marching import Marcher, travel_time
from apf_mj.nav.unknown import slow_unknown

if TYPE_CHECKING:
    from apf_mj.nav.mapping import OccupancyGrid


@kernel
def speeds(grid: GridArrays) -> np.ndarray:
    """Each cell's relative travel speed [-]: 0.25 in the inner band, 0.5 in the outer, else 1."""
    inner, outer = grid.inner, grid.outer
    ni, nj = inner.shape
    if grid.bands < 3:  # no comfort bands: the open everywhere
        return np.ones((ni, nj))
    speed = np.empty((ni, nj))
    for i in range(ni):
        for j in range(nj):
            speed[i, j] = 0.25 if inner[i, j] > 0 else 0.5 if outer[i, j] > 0 else 1.0
    return speed


@kernel
def planning_mask(grid: GridArrays, gi: int, gj: int) -> np.ndarray:
    """The cells a plan to the goal in cell ``(gi, gj)`` never enters.

    The blocked cells, but within the inflation's disc of the goal only the occupied ones,
    and never the goal's own cell.
    """
    inflated, occupied, disc = grid.inflated, grid.occupied, grid.disc
    ni, nj = inflated.shape
    mask = np.empty((ni, nj), dtype=np.bool_)
    flat_mask, flat_inflated = mask.ravel(), inflated.ravel()
    for k in range(ni * nj):
        flat_mask[k] = flat_inflated[k] > 0
    for k in range(disc.shape[0]):
        a, b = gi + disc[k, 0], gj + disc[k, 1]
        if 0 <= a < ni and 0 <= b < nj:
            mask[a, b] = occupied[a, b]
    if 0 <= gi < ni and 0 <= gj < nj:
        mask[gi, gj] = False
    return mask


def goal_mask(grid: OccupancyGrid, goal: np.ndarray) -> tuple[np.ndarray, tuple[int, int]]:
    """The cells a plan to ``goal`` never enters (a new array), and the goal's cell.

    The grid grows to hold the goal first.
    """
    grid.fit(np.asarray(goal).reshape(1, 2), grid.inflation + grid.resolution)
    gi, gj = grid.cell(goal)
    return planning_mask(grid.arrays, gi, gj), (gi, gj)


def navigation(grid: OccupancyGrid, goal: np.ndarray, comfort: float | None = None,
               narrow: float = 0.0) -> np.ma.MaskedArray:
    """Travel cost from every free cell to ``goal`` [m], masked where unreachable.

    Travel in the grid's comfort bands costs two and four times more than in the open, so
    the cheapest way keeps its distance from obstacles where there is room and runs down
    the middle of gaps where there is not (:func:`travel_costs`; a grid without bands
    marches with scikit-fmm). The goal's own neighbourhood (within ``inflation``) is kept
    open unless a hit lies in it, so a goal close to an obstacle stays reachable.

    Args:
        grid: The grid, grown to hold the goal first.
        goal: Goal position (2,) [m].
        comfort: If given and the grid has no bands, a band of this width [m] is made
            for this call from a distance transform (slower).
        narrow: If > 0, the march stops at this cost [m]; cells beyond it are masked.

    Returns:
        The cost [m] from the goal cell's centre (0 there); everything masked when the goal
        is walled in.
    """
    if grid.arrays.bands == 3:
        cost = travel_costs(grid, goal, narrow)
        return np.ma.MaskedArray(cost, ~np.isfinite(cost))
    mask, (gi, gj) = goal_mask(grid, goal)
    phi = np.ones(grid.shape)
    phi[gi, gj] = -1.0
    options = {"narrow": narrow} if narrow > 0 else {}
    try:
        if comfort and mask.any():
            clearance = np.ma.filled(skfmm.distance(np.where(mask, -1.0, 1.0),
                                                    dx=grid.resolution), 0.0)
            speed = 0.2 + 0.8 * np.clip(clearance / comfort, 0.0, 1.0)
            distance = skfmm.travel_time(np.ma.MaskedArray(phi, mask), speed,
                                         dx=grid.resolution, **options)
        else:
            distance = skfmm.distance(np.ma.MaskedArray(phi, mask), dx=grid.resolution,
                                      **options)
    except ValueError:  # nothing reachable: the goal is walled in
        return np.ma.MaskedArray(np.full(grid.shape, np.inf), np.ones(grid.shape, bool))
    distance = np.ma.MaskedArray(np.ma.getdata(distance) + 0.5 * grid.resolution,
                                 np.ma.getmaskarray(distance))
    distance[gi, gj] = 0.0
    return distance


def travel_costs(grid: OccupancyGrid, goal: np.ndarray, narrow: float = 0.0,
                 near: tuple[np.ndarray, float] | None = None, room: float = 0.0,
                 marcher: Marcher | None = None, keep: float = 0.0, unknown: float = 1.0
                 ) -> np.ndarray:
    """:func:`navigation` of a grid with comfort bands, inf where unreachable, unmasked.

    The fast march of :func:`~apf_mj.nav.marching.travel_time`.

    Args:
        grid: The grid, grown to hold the goal first.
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
        unknown: Travel through unknown space costs this many times more than through the
            open (:func:`~apf_mj.nav.unknown.slow_unknown`) [-], >= 1.

    Returns:
        The cost [m] from the goal cell's centre (0 there), a new array (the marcher's own,
        read-only, if one is given); inf everywhere when the goal is walled in.

    Raises:
        ParameterError: The grid has no comfort bands, ``near`` is not a finite point
            and reach, ``keep`` is not finite and >= 0, or ``unknown`` is not finite and >= 1.
    """
    if grid.arrays.bands != 3:
        raise ParameterError("travel costs need a grid with comfort bands (comfort > 0)")
    if not 0 <= keep < math.inf:
        raise ParameterError(f"keep must be finite and >= 0 [m], got {keep}")
    if not 1 <= unknown < math.inf:
        raise ParameterError(f"unknown must be finite and >= 1 [-], got {unknown}")
    if near is not None:
        point, reach = np.asarray(near[0], dtype=float), float(near[1])
        if point.shape != (2,) or not np.all(np.isfinite(point)):
            raise ParameterError(f"near: the point must be (x, y), finite [m], got {near[0]}")
        if not 0 <= reach < math.inf:
            raise ParameterError(f"near: the reach must be finite and >= 0 [m], got {reach}")
    mask, (gi, gj) = goal_mask(grid, goal)  # the grid grows to hold the goal first
    ni, nj = grid.shape
    # The march goes from cell to neighbouring cell: with every neighbour of the goal's
    # blocked (or off the grid), it would go nowhere, and the goal is walled in.
    if all(not (0 <= a < ni and 0 <= b < nj) or mask[a, b]
           for a, b in ((gi - 1, gj), (gi + 1, gj), (gi, gj - 1), (gi, gj + 1))):
        return np.full(grid.shape, math.inf)
    window = None
    if near is not None:
        (ci, cj), k = grid.cell(point), int(math.ceil(reach / grid.resolution))
        window = (ci - k, ci + k + 1, cj - k, cj + k + 1)
    speed = speeds(grid.arrays)
    if unknown > 1:
        slow_unknown(grid.arrays, speed, float(unknown))
    if marcher is not None:
        cost = marcher.march(speed, mask, (gi, gj), grid.resolution, grid.origin,
                             narrow, window, room, keep)
    else:
        cost = travel_time(speed, mask, (gi, gj), grid.resolution, narrow,
                           near=window, room=room, keep=keep)
    return cost

