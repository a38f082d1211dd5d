"""What a run will need, checked against the world before it starts.

The escape method's map is a grid over what the robot senses; it can grow to the whole world
(every obstacle, the start and the goal, with the sensors' reach around them). Its size is
bounded from the world's extent before the run, so a cell size too fine for the world is refused
with the finest one that fits, instead of asking for gigabytes mid-run.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.model.floorplan import world_bounds
from apf_mj.model.world import Scenario

MAX_GRID_CELLS = 25_000_000
"""Most cells the escape map may need over a world: about a gigabyte of grids and fields."""
CHECKED = ("resolution", "map_margin", "margin", "comfort")
"""The settings :func:`check_run` judges against the world (a ParameterError names one)."""
UNSEEN_REACH = 10.0
"""Sensor reach assumed where the rangefinders set no cutoff [m]."""


def check_run(scenario: Scenario, controller: object) -> None:
    """Refuse a controller whose map would not fit this world in :data:`MAX_GRID_CELLS`.

    Args:
        scenario: The world and robot.
        controller: Any controller; only one with escape parameters (``escape``) has a map.

    Raises:
        ParameterError: The map's cell size (``resolution``) is too fine for the world, or
            coarser than the whole map; or ``margin`` and ``comfort`` grow its walls by more
            than :data:`MAX_GROWTH_CELLS` cells.
    """
    escape = getattr(controller, "escape", None)
    resolution = getattr(escape, "resolution", None)
    if resolution is None:
        return
    cutoff = scenario.robot.ray_cutoff
    reach = float(np.max(cutoff[np.isfinite(cutoff)])) if np.isfinite(cutoff).any() \
        else UNSEEN_REACH
    lower, upper = world_bounds(scenario, reach + float(getattr(escape, "map_margin", 0.0)))
    with np.errstate(over="ignore"):  # an endless map is refused just below
        width, height = (float(v) for v in upper - lower)
    if not (math.isfinite(width) and math.isfinite(height)):
        raise ParameterError(f"map_margin {getattr(escape, 'map_margin', 0.0):g} m is too "
                             f"large: the map of world {scenario.name} would be endless",
                             "map_margin")
    if resolution > min(width, height):  # maps nothing; at 1e308 m its corners overflowed
        raise ParameterError(
            f"resolution {resolution:g} m is coarser than the whole map of world "
            f"{scenario.name} ({width:.0f} x {height:.0f} m with the sensors' reach); use at "
            f"most {min(width, height):.2g} m", "resolution")
    with np.errstate(over="ignore"):  # a cell of 1e-308 m: endless, refused just below
        cells = float(np.ceil(width / resolution) * np.ceil(height / resolution))
    if cells > MAX_GRID_CELLS:
        _check_margin(scenario, reach, float(resolution), float(getattr(escape, "map_margin", 0.0)))
        finest = math.sqrt(width * height / MAX_GRID_CELLS)
        raise ParameterError(
            f"resolution {resolution:g} m is too fine for world {scenario.name} ({width:.0f} x "
            f"{height:.0f} m with the sensors' reach): its map could need {cells:.3g} cells, "
            f"more than the {MAX_GRID_CELLS:,} allowed; use {finest:.2g} m or coarser",
            "resolution")
    _check_growth(escape, float(resolution),
                  float(getattr(controller, "radius", scenario.robot.radius)))


def _check_margin(scenario: Scenario, reach: float, resolution: float, margin: float) -> None:
    """Name ``map_margin`` [m] as the map's fault where the map fits without it.

    Raises:
        ParameterError: The map with the sensors' ``reach`` [m] alone would fit in
            :data:`MAX_GRID_CELLS` cells of ``resolution`` [m], so ``map_margin`` is too large.
    """
    lower, upper = world_bounds(scenario, reach)
    width, height = (float(v) for v in upper - lower)
    with np.errstate(over="ignore"):  # a cell of 1e-308 m: the resolution's fault, not this
        cells = float(np.ceil(width / resolution) * np.ceil(height / resolution))
    if cells <= MAX_GRID_CELLS:
        raise ParameterError(
            f"map_margin {margin:g} m is too large for world {scenario.name}: with it the map "
            f"could need more than the {MAX_GRID_CELLS:,} cells allowed at resolution "
            f"{resolution:g} m; use a smaller map_margin", "map_margin")


MAX_GROWTH_CELLS = 1000
"""Most cells the escape map may grow a wall by (the robot's radius, ``margin`` and ``comfort``):
each wall cell is grown by a disc of offsets, about three million of them at this many."""


def _check_growth(escape: object, resolution: float, radius: float) -> None:
    """Refuse a ``margin`` and ``comfort`` that grow the map's walls by discs beyond reason.

    Raises:
        ParameterError: ``radius`` [m] + margin + comfort is more than
            :data:`MAX_GROWTH_CELLS` cells of ``resolution`` [m].
    """
    margin, comfort = (float(getattr(escape, name, 0.0)) for name in ("margin", "comfort"))
    reach = radius + margin + comfort
    if reach / resolution > MAX_GROWTH_CELLS:
        raise ParameterError(
            f"margin {margin:g} m and comfort {comfort:g} m grow the map's walls by "
            f"{reach:g} m with the robot's radius, {reach / resolution:.3g} cells of "
            f"{resolution:g} m, more than the {MAX_GROWTH_CELLS:,} allowed; use a coarser "
            f"resolution or less margin + comfort",
            "margin" if margin >= comfort else "comfort")
