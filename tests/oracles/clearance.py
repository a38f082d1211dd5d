"""The obstacles' lower bounds of distance, array at a time (``sim.sensing.lower_bounds``)."""

import numpy as np

from apf_mj.sim.sensing import ObstacleBounds


def distance_lower_bounds(centre: np.ndarray, bounds: ObstacleBounds, reach: float
                          ) -> np.ndarray:
    """A lower bound of each obstacle's distance from a geom [m], shape (K,).

    The geom lies within ``reach`` [m] of ``centre`` (3,) [m], so its distance to an obstacle is
    at least the distance from ``centre`` to the obstacle's bounding box (a cylinder: to the
    cylinder itself) or to its bounding sphere, whichever is larger, less ``reach``. Along a
    wall the box is exact where a sphere is half the wall's length too close. It bounds the gap
    between geoms apart; of geoms that overlap it says only that they may (a bound <= 0).
    """
    offset = centre - bounds.pos
    local = np.einsum("ki,kij->kj", offset, bounds.rot)
    outside = np.maximum(np.abs(local - bounds.box_centre) - bounds.box_half, 0.0)
    bound = np.maximum(np.sqrt(np.add.reduce(outside * outside, axis=1)),
                       np.sqrt(np.add.reduce(offset * offset, axis=1)) - bounds.rbound)
    radial = np.maximum(np.hypot(local[:, 0], local[:, 1]) - bounds.box_half[:, 0], 0.0)
    axial = np.maximum(np.abs(local[:, 2]) - bounds.box_half[:, 2], 0.0)
    bound = np.where(bounds.cylinder, np.maximum(bound, np.hypot(radial, axial)), bound)
    return bound - reach
