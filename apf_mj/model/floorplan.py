"""The known floor plan of a world: occupied cells and the shortest free path through them.

Pure NumPy plus scikit-fmm. The world's geometry is used for building and scoring worlds only;
the controller never sees it. The shortest collision-free path for a disc robot is the geodesic
distance from start to goal through the free cells of the obstacles' floor plan grown by the
robot's radius.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np
import skfmm

from apf_mj.model.robot import footprint_height
from apf_mj.model.world import Obstacle, Scenario

SCORING_RESOLUTION = 0.05
"""Cell size of the floor plan used for the shortest path [m]."""


def floor_plan(obstacles: Sequence[Obstacle], lower: np.ndarray, upper: np.ndarray,
               resolution: float, heights: Iterable[float]) -> tuple[np.ndarray, np.ndarray]:
    """Cells whose centre lies inside an obstacle at any of ``heights`` [m].

    Returns:
        The occupied cells (nx, ny) and the grid origin (its lower corner) [m].
    """
    origin = np.floor(np.asarray(lower, dtype=float) / resolution) * resolution
    shape = np.ceil((np.asarray(upper, dtype=float) - origin) / resolution).astype(int)
    occupied = np.zeros(shape, dtype=bool)
    for obstacle in obstacles:
        lo, hi = obstacle.footprint_bounds()
        i0, j0 = np.maximum(np.floor((lo - origin) / resolution).astype(int), 0)
        i1, j1 = np.minimum(np.ceil((hi - origin) / resolution).astype(int) + 1, shape)
        if i0 >= i1 or j0 >= j1:
            continue
        ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
        xy = origin + (np.stack([ii.ravel(), jj.ravel()], axis=1) + 0.5) * resolution
        inside = np.zeros(len(xy), dtype=bool)
        for z in heights:
            inside |= obstacle.contains_points(np.c_[xy, np.full(len(xy), z)])
        occupied[ii.ravel()[inside], jj.ravel()[inside]] = True
    return occupied, origin


def shortest_path_length(occupied: np.ndarray, origin: np.ndarray, resolution: float,
                         start: np.ndarray, goal: np.ndarray, radius: float,
                         clearance: np.ndarray | None = None) -> float:
    """Length of the shortest path for a disc of ``radius`` [m] from ``start`` to ``goal``.

    ``clearance`` is :func:`clearance_map` of ``occupied``, where the caller has it already
    (to ask again for another radius); it is worked out if not given.

    Returns:
        The length [m]; inf when no path exists.
    """
    if clearance is None:
        clearance = clearance_map(occupied, resolution)
    blocked = clearance <= radius
    cell = lambda p: tuple(np.floor((np.asarray(p) - origin) / resolution).astype(int))  # noqa: E731
    gi, gj = cell(goal)
    si, sj = cell(start)
    if not (0 <= gi < occupied.shape[0] and 0 <= gj < occupied.shape[1]
            and 0 <= si < occupied.shape[0] and 0 <= sj < occupied.shape[1]):
        return math.inf
    blocked[gi, gj] = blocked[si, sj] = False
    phi = np.ones(occupied.shape)
    phi[gi, gj] = -1.0
    try:
        distance = skfmm.distance(np.ma.MaskedArray(phi, blocked), dx=resolution)
    except ValueError:
        return math.inf
    if np.ma.is_masked(distance[si, sj]):
        return math.inf
    return float(distance[si, sj]) + 0.5 * resolution


def clearance_map(occupied: np.ndarray, resolution: float) -> np.ndarray:
    """Distance from every cell centre to the nearest occupied cell [m] (inf if none)."""
    if not occupied.any():
        return np.full(occupied.shape, np.inf)
    phi = np.where(occupied, -1.0, 1.0)
    distance = skfmm.distance(phi, dx=resolution)
    return np.where(occupied, 0.0, np.ma.filled(distance, np.inf) + 0.5 * resolution)


def world_bounds(scenario: Scenario, margin: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """A box holding the start, the goal and every obstacle, with ``margin`` around [m]."""
    corners = [scenario.start.xy, scenario.goal]
    for obstacle in scenario.obstacles:
        corners.extend(obstacle.footprint_bounds())
    points = np.array(corners)
    return points.min(axis=0) - margin, points.max(axis=0) + margin


def shortest_path(scenario: Scenario, radius: float | None = None) -> float:
    """Shortest collision-free path, start to goal, for a disc of ``radius`` [m].

    The disc defaults to the circle the robot's footprint fits in.
    """
    lower, upper = world_bounds(scenario)
    model, robot = scenario.model, scenario.robot
    top = footprint_height(model, robot)
    occupied, origin = floor_plan(scenario.obstacles, lower, upper, SCORING_RESOLUTION,
                                  np.linspace(0.02, top, 4))
    return shortest_path_length(occupied, origin, SCORING_RESOLUTION, scenario.start.xy,
                                scenario.goal, robot.radius if radius is None else radius)
