"""What the robot makes of the movers, in Foxglove: an arrow for each one's estimated velocity.

A run whose controller tracks movers (``track=1``, :mod:`apf_mj.nav.moving`) adds one topic
(:data:`ESTIMATE_TOPICS`):

- ``/apf/movers``: at every update, for each mover the controller's tracker reports
  (``sight.movers``), an arrow from its estimated centre along its estimated velocity, as
  long as the way it would go in :data:`ARROW_SECONDS`, and a flat disc of its estimated
  radius. They are drawn in the robot's frame (``base_link``), where the robot sees them.

It sits beside ``/scene/movers``, which draws where the movers truly are, so the two can be
compared. A controller that does not track (``track=0``) adds no topic. The row of an update
(:mod:`~apf_mj.record.row`) holds :data:`SLOTS` estimates of :data:`NUMBERS` numbers, NaN
where there is none; a tracker reporting more than that has the nearest drawn.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CylinderPrimitive,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    Timestamp,
    Vector3,
)

from apf_mj.nav.tracking import Movers
from apf_mj.record.topic_table import BASE_FRAME

ESTIMATE_TOPICS = {"/apf/movers": "foxglove.SceneUpdate"}
"""The topic a tracking controller's recording adds, and its schema."""
SLOTS = 16
"""Estimated movers a row holds at most."""
NUMBERS = 5
"""Numbers per estimate: centre (2) [m], velocity (2) [m/s], radius [m]."""
ARROW_SECONDS = 1.0
"""An arrow is as long as the way its mover goes in this long [s]."""
HEIGHT = 1.1
"""Height of the arrows above the floor [m]: over the movers' tops."""
ARROW_COLOR = Color(r=1.0, g=0.3, b=0.9, a=1.0)
DISC_COLOR = Color(r=1.0, g=0.3, b=0.9, a=0.35)


class Sighted(Protocol):
    """What a tracking controller's ``sight`` offers: the tracker's movers after an update."""

    @property
    def movers(self) -> Movers:
        """The confirmed movers of the last update."""
        ...


def sight_of(controller: object) -> Sighted | None:
    """The controller's sight of the movers, or None if it does not track them."""
    return getattr(controller, "sight", None)


def estimate_numbers(movers: Movers, position: np.ndarray, out: np.ndarray) -> None:
    """Write ``movers`` into ``out`` (:data:`SLOTS` x :data:`NUMBERS`), NaN where none.

    Where there are more than :data:`SLOTS`, the ones nearest ``position`` (2,) [m] are kept.
    """
    out[:] = np.nan
    count = len(movers.radii)
    if not count:
        return
    order = np.arange(count)
    if count > SLOTS:
        gaps = np.hypot(movers.centres[:, 0] - position[0], movers.centres[:, 1] - position[1])
        order = np.argsort(gaps, kind="stable")[:SLOTS]
    k = len(order)
    out[:k, 0:2] = movers.centres[order]
    out[:k, 2:4] = movers.velocities[order]
    out[:k, 4] = movers.radii[order]


def estimates_update(numbers: Sequence[float], base: Sequence[float], timestamp: Timestamp
                     ) -> SceneUpdate:
    """``/apf/movers`` from a row's estimates, in ``base_link``.

    Args:
        numbers: :data:`SLOTS` x :data:`NUMBERS` numbers in the world frame, NaN where none.
        base: The base's position (3) [m] and quaternion (w, x, y, z): where ``base_link`` is.
        timestamp: The update's time.
    """
    bx, by, bz, w, _, _, z = base
    yaw = 2.0 * math.atan2(z, w)  # the base turns about the vertical only
    c, s = math.cos(yaw), math.sin(yaw)
    arrows, discs = [], []
    for k in range(SLOTS):
        x, y, vx, vy, radius = numbers[NUMBERS * k:NUMBERS * (k + 1)]
        if not math.isfinite(x):
            continue
        dx, dy = x - bx, y - by
        px, py = c * dx + s * dy, -s * dx + c * dy
        ux, uy = c * vx + s * vy, -s * vx + c * vy
        length = ARROW_SECONDS * math.hypot(ux, uy)
        half = 0.5 * math.atan2(uy, ux)
        arrows.append(ArrowPrimitive(
            pose=Pose(position=Vector3(x=px, y=py, z=HEIGHT - bz),
                      orientation=Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))),
            shaft_length=0.75 * length, shaft_diameter=0.05, head_length=0.25 * length,
            head_diameter=0.12, color=ARROW_COLOR))
        discs.append(CylinderPrimitive(
            pose=Pose(position=Vector3(x=px, y=py, z=HEIGHT - bz),
                      orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
            size=Vector3(x=2.0 * radius, y=2.0 * radius, z=0.02), bottom_scale=1.0,
            top_scale=1.0, color=DISC_COLOR))
    return SceneUpdate(entities=[SceneEntity(timestamp=timestamp, frame_id=BASE_FRAME,
                                             id="mover_estimates", arrows=arrows,
                                             cylinders=discs)])
