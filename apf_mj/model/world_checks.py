"""The checks a world's geoms and start pass before a run: finite, in range, held up.

:func:`check_geoms` refuses geoms at non-finite or absurd positions or sizes, and
:func:`check_support` a start or goal with no floor under it; the limits are this module's
constants, which the importers (SDF, ROS maps, fleets) take too.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from pathlib import Path

import mujoco
import numpy as np

from apf_mj.errors import ModelError, PlacementError

MAX_EXTENT = 1e4
"""Largest geom size, and farthest geom from the origin, that a world may have [m]."""
SUPPORT_DROP = 0.05
"""How far below the start a floor may lie and still hold the robot up [m]."""
MAX_TIMESTEP = 0.1
"""Longest physics step a robot's ``<option timestep>`` may ask for [s]."""
MAX_FLOOR_TILT = 1.0
"""Most a colliding plane's normal may lean from straight up [deg]: every plane is a floor."""


def _geom_label(model: mujoco.MjModel, g: int) -> str:
    """What follows ``geom`` in a message: its name quoted, or its number if it has none."""
    return repr(model.geom(g).name) if model.geom(g).name else f"{g} (unnamed)"


def check_geoms(model: mujoco.MjModel, data: mujoco.MjData, path: Path) -> None:
    """Refuse geoms at non-finite or absurd positions, or of non-finite or absurd sizes.

    A plane's size only sets how it is drawn, so only its position is checked. A colliding
    plane is a floor to apf-mj (no obstacle): one tilted from the floor's level by more than
    :data:`MAX_FLOOR_TILT` is an endless wall the robot would be pushed out of, and is refused.
    """
    plane = model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE
    colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    normal_z = data.geom_xmat[:, 8]  # the z of the geom's z axis, a plane's normal
    tilted = plane & colliding & ~(normal_z >= np.cos(np.radians(MAX_FLOOR_TILT)))
    if tilted.any():
        g = int(np.flatnonzero(tilted)[0])
        lean = float(np.degrees(np.arccos(np.clip(normal_z[g], -1.0, 1.0))))
        raise ModelError(f"world file {path}: geom {_geom_label(model, g)} is a plane "
                         f"tilted {lean:.3g} degrees from level: every colliding plane is a "
                         "floor, facing up; make a wall a box, or the plane visual only "
                         "(contype=\"0\" conaffinity=\"0\")")
    size = np.where(plane[:, None], 0.0, model.geom_size)
    for what, values in (("position", data.geom_xpos), ("size", size)):
        bad = ~np.all(np.isfinite(values) & (np.abs(values) <= MAX_EXTENT), axis=1)
        if bad.any():
            g = int(np.flatnonzero(bad)[0])
            shown = " ".join(f"{v:g}" for v in values[g])
            more = f" (and {int(bad.sum()) - 1} more geoms)" if bad.sum() > 1 else ""
            raise ModelError(f"world file {path}: geom {_geom_label(model, g)} has {what} "
                             f"{shown}: every value must be finite and at most "
                             f"{MAX_EXTENT:g} m{more}")


def check_support(model: mujoco.MjModel, data: mujoco.MjData, xy: Sequence[float] | np.ndarray,
                  where: str, which: str = "start", given: bool = False,
                  skip: Collection[int] = ()) -> None:
    """Refuse a start or goal with no colliding floor (a plane, or any colliding geom) under it.

    Args:
        model: The world (with or without robots in it).
        data: Its data, kinematics computed.
        xy: The start's or goal's position (x, y) [m].
        where: Names the world (and the robot) in the message.
        which: ``start`` (the robot would fall) or ``goal`` (the robot could never stand
            there: a goal past the floor's edge).
        given: Whether the caller gave the pose (not the world's site).
        skip: Geoms that are no floor (a robot's, a mover's), looked through as visual ones.

    Raises:
        PlacementError: Nothing within :data:`SUPPORT_DROP` below ``xy`` collides.
    """
    colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    colliding[list(skip)] = False
    point = np.array([xy[0], xy[1], SUPPORT_DROP])
    down = np.array([0.0, 0.0, -1.0])
    hit = np.zeros(1, dtype=np.int32)
    travelled = 0.0
    for _ in range(16):  # look through visual-only geoms below, up to a point
        distance = mujoco.mj_ray(model, data, point, down, None, 1, -1, hit)
        if distance < 0 or travelled + distance > 2 * SUPPORT_DROP:
            break
        if colliding[hit[0]]:
            return
        travelled += distance + 1e-6
        point = point + down * (distance + 1e-6)
    below = f"no colliding floor within {SUPPORT_DROP:g} m below it"
    text = (f"nothing holds the robot up at the start ({xy[0]:g}, {xy[1]:g}): {below}; the "
            "robot would fall" if which == "start" else
            f"the goal ({xy[0]:g}, {xy[1]:g}) is off the floor: {below}; the robot could "
            "never stand there")
    raise PlacementError(f"{where}: {text}", which, given)
