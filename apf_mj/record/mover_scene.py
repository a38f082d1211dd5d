"""The movers in Foxglove: a frame each on ``/tf``, their shapes, their trails.

A world with movers adds two topics (:data:`MOVER_TOPICS`) and a frame per mover:

- ``/tf``: ``world -> mover/<name>`` at every update, the mover's pose (a message of its own,
  beside the robot's frames);
- ``/scene/movers``: each mover's shape in its own frame, so that it moves with the frame;
  published with the static scene (at the start, then every second) and latched;
- ``/scene/mover_trails``: where each mover was over the last :data:`TRAIL_POINTS` trail
  updates, one line strip each, at the robot trail's rate.

A static world's recording has neither topic.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np
from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

from apf_mj.model.movers import Mover
from apf_mj.record.scene import ORIGIN, ScenePrimitives
from apf_mj.record.topic_table import WORLD_FRAME

MOVER_TOPICS = {
    "/scene/movers": "foxglove.SceneUpdate",
    "/scene/mover_trails": "foxglove.SceneUpdate",
}
"""The topics a recording of a world with movers adds, and their schemas."""
TRAIL_POINTS = 50
"""Points each mover's trail keeps: 10 s at the trail's 5 Hz."""


def mover_frame(name: str) -> str:
    """The frame of mover ``name``: ``mover/<name>``."""
    return f"mover/{name}"


def _color(rgba: Sequence[float]) -> Color:
    r, g, b, a = (float(v) for v in rgba)
    return Color(r=r, g=g, b=b, a=a if a > 0 else 1.0)


def movers_update(movers: Sequence[Mover], geoms: np.ndarray, timestamp: Timestamp
                  ) -> SceneUpdate:
    """``/scene/movers``: each mover's first geom in its frame.

    ``geoms`` holds each one's size (3) [m] and colour (4). A capsule is drawn as a cylinder
    of its full length, a box as a cube, a sphere or an ellipsoid as a sphere.
    """
    entities = []
    for mover, geom in zip(movers, geoms, strict=True):
        s, color = geom[:3], _color(geom[3:])
        shape: ScenePrimitives = {}
        if mover.kind in ("cylinder", "capsule"):
            length = 2 * s[1] + (2 * s[0] if mover.kind == "capsule" else 0.0)
            shape["cylinders"] = [CylinderPrimitive(
                pose=ORIGIN, size=Vector3(x=2 * s[0], y=2 * s[0], z=float(length)),
                bottom_scale=1.0, top_scale=1.0, color=color)]
        elif mover.kind == "box":
            shape["cubes"] = [CubePrimitive(pose=ORIGIN, size=Vector3(
                x=2 * s[0], y=2 * s[1], z=2 * s[2]), color=color)]
        else:
            size = s if mover.kind == "ellipsoid" else s[[0, 0, 0]]
            shape["spheres"] = [SpherePrimitive(pose=ORIGIN, size=Vector3(
                x=2 * size[0], y=2 * size[1], z=2 * size[2]), color=color)]
        entities.append(SceneEntity(timestamp=timestamp, frame_id=mover_frame(mover.name),
                                    id=f"mover/{mover.name}", **shape))
    return SceneUpdate(entities=entities)


def mover_frames(names: Sequence[str], poses: Sequence[float], timestamp: Timestamp
                 ) -> FrameTransforms:
    """``/tf``'s movers message: ``world -> mover/<name>`` for each of ``names``.

    ``poses`` holds 7 numbers a mover: position (3) [m], quaternion (w, x, y, z).
    """
    transforms = []
    for k, name in enumerate(names):
        x, y, z, w, qx, qy, qz = poses[7 * k:7 * k + 7]
        transforms.append(FrameTransform(
            timestamp=timestamp, parent_frame_id=WORLD_FRAME, child_frame_id=mover_frame(name),
            translation=Vector3(x=x, y=y, z=z), rotation=Quaternion(x=qx, y=qy, z=qz, w=w)))
    return FrameTransforms(transforms=transforms)


class MoverTrails:
    """Where each mover was lately, and the ``/scene/mover_trails`` update of it."""

    def __init__(self, names: Sequence[str]) -> None:
        """Empty trails for the movers ``names``."""
        self._names = list(names)
        self._points: list[deque[Point3]] = [deque(maxlen=TRAIL_POINTS) for _ in names]

    def add(self, poses: Sequence[float]) -> None:
        """Add each mover's position, from ``poses`` as :func:`mover_frames` takes them."""
        for k, trail in enumerate(self._points):
            trail.append(Point3(x=poses[7 * k], y=poses[7 * k + 1], z=0.03))

    def update(self, timestamp: Timestamp) -> SceneUpdate:
        """The trails, one grey line strip a mover, in the ``world`` frame."""
        return SceneUpdate(entities=[SceneEntity(
            timestamp=timestamp, frame_id=WORLD_FRAME, id=f"mover_trail/{name}",
            lines=[LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=ORIGIN,
                                 thickness=0.03, scale_invariant=False, points=list(points),
                                 color=Color(r=0.6, g=0.6, b=0.6, a=0.8))])
            for name, points in zip(self._names, self._points, strict=True) if len(points) > 1])
