"""Indoor floor layouts: what each draws from a random source, before any MJCF.

Each layout is a function ``draw(rng, spec) -> Plan``: :mod:`~apf_mj.model.layouts.rooms`,
:mod:`~apf_mj.model.layouts.office`, :mod:`~apf_mj.model.layouts.maze` and
:mod:`~apf_mj.model.layouts.hall`. Walls between rectangular spaces come from
:mod:`~apf_mj.model.layouts.partition`.
"""

from collections.abc import Callable

import numpy as np

from apf_mj.model.layouts import hall, maze, office, rooms
from apf_mj.model.layouts.plan import Block, Column, Door, Plan
from apf_mj.model.layouts.spec import LayoutSpec

LAYOUTS: dict[str, Callable[[np.random.Generator, LayoutSpec], Plan]] = {
    "rooms": rooms.draw,
    "office": office.draw,
    "maze": maze.draw,
    "hall": hall.draw,
}
"""Every layout by name."""

__all__ = ["LAYOUTS", "Block", "Column", "Door", "LayoutSpec", "Plan"]
