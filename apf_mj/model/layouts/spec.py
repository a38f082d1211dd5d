"""What every layout is drawn from: the floor's bounds and the sizes of its parts."""

from __future__ import annotations

from dataclasses import dataclass

from apf_mj.model.layouts.partition import Rect


@dataclass(frozen=True)
class LayoutSpec:
    """The frame a layout is drawn in.

    Attributes:
        bounds: The floor between the outer walls' centre lines, ``x0, y0, x1, y1`` [m].
        outer_thickness: Thickness of the outer walls [m].
        wall_thickness: Range of the inner walls' thickness [m].
        door_width: Range of the doors' clear width [m].
    """

    bounds: Rect
    outer_thickness: float = 0.3
    wall_thickness: tuple[float, float] = (0.1, 0.25)
    door_width: tuple[float, float] = (0.8, 1.2)

    @property
    def width(self) -> float:
        """Extent along x [m]."""
        return self.bounds[2] - self.bounds[0]

    @property
    def height(self) -> float:
        """Extent along y [m]."""
        return self.bounds[3] - self.bounds[1]
