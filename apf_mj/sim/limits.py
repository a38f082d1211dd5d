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
UNSEEN_REACH = 10.0
"""Sensor reach assumed where the rangefinders set no cutoff [m]."""


def check_run(scenario: Scenario, controller: object) -> None:
    """Refuse a controller whose map would not fit this world in :data:`MAX_GRID_CELLS`.

    Args:
        scenario: The world and robot.
        controller: Any controller; only one with escape parameters (``escape``) has a map.

    Raises:
        ParameterError: The map's cell size (``resolution``) is too fine for the world.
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
    cells = math.ceil(width / resolution) * math.ceil(height / resolution)
    if cells > MAX_GRID_CELLS:
        finest = math.sqrt(width * height / MAX_GRID_CELLS)
        raise ParameterError(
            f"resolution {resolution:g} m is too fine for world {scenario.name} ({width:.0f} x "
            f"{height:.0f} m with the sensors' reach): its map could need {cells:.3g} cells, "
            f"more than the {MAX_GRID_CELLS:,} allowed; use {finest:.2g} m or coarser",
            "resolution")
