"""Where a robot's rangefinders may be: on its chassis or a part fixed to it, level.

The controller reads each ray's bearing once, in ``base_link``, and takes its range as a
distance across the floor (:class:`~apf_mj.model.robot.Robot`). A ray on a body that turns
on a joint (a wheel) sweeps away from that bearing as the body turns; a ray tilted to the
floor or the sky reads the floor or nothing. Either scan is wrong with no word of why.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from apf_mj.errors import ModelError

MAX_RAY_TILT = math.radians(5.0)
"""Most a ray may point above or below level in the chassis' frame [rad]: 5 degrees."""


def check_ray_mounts(model: mujoco.MjModel, sensors: list[int], root: int, axes: np.ndarray,
                     prefix: str = "") -> None:
    """Refuse rangefinders on a body that moves against ``root``, or tilted from level.

    Args:
        model: The compiled model.
        sensors: The rangefinders' sensor ids.
        root: The robot's root body (the chassis).
        axes: Each ray's direction in the chassis' frame (N, 3), as ``sensors``.
        prefix: The robot's name prefix, left off the names in the message.

    Raises:
        ModelError: Naming the first such ray and its body, or its tilt [deg].
    """
    for sensor, axis in zip(sensors, axes, strict=True):
        name = model.sensor(sensor).name.removeprefix(prefix)
        body = int(model.site_bodyid[model.sensor_objid[sensor]])
        while body != root:
            if int(model.body_jntnum[body]) > 0:
                raise ModelError(
                    f"robot rangefinder {name!r} is on body "
                    f"{model.body(body).name.removeprefix(prefix)!r}, which moves on its "
                    "joint; mount the rays on the chassis or a body fixed to it")
            body = int(model.body_parentid[body])
        tilt = math.asin(min(1.0, abs(float(axis[2])) / max(float(np.linalg.norm(axis)), 1e-12)))
        if tilt > MAX_RAY_TILT:
            raise ModelError(
                f"robot rangefinder {name!r} points {math.degrees(tilt):.0f} degrees "
                f"{'below' if axis[2] < 0 else 'above'} level, more than the "
                f"{math.degrees(MAX_RAY_TILT):g} degrees allowed: its site's z axis is the "
                "ray, and it must lie across the floor (zaxis=\"1 0 0\" looks ahead)")
