"""The first contact between the robot and an obstacle, array at a time."""

import numpy as np


def first_touch(pairs: np.ndarray, robot: np.ndarray, obstacle: np.ndarray) -> int:
    """The first of the contacts' geom ``pairs`` (ncon, 2) joining robot and obstacle, or -1."""
    a, b = pairs[:, 0], pairs[:, 1]
    touching = (robot[a] & obstacle[b]) | (robot[b] & obstacle[a])
    return int(np.flatnonzero(touching)[0]) if touching.any() else -1
