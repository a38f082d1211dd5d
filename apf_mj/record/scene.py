"""The world's scene for Foxglove: the obstacles, the goal, the trail and the force arrows.

Each is a ``foxglove.SceneUpdate`` in the ``world`` frame: ``/scene/obstacles`` (the obstacles
and the goal), ``/scene/path`` (the trail) and ``/apf/forces`` (the arrows, built from numbers
so that a template encodes them, :mod:`~apf_mj.record.update_messages`). The robot's own geoms
are :mod:`~apf_mj.record.robot_scene`'s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, TypedDict

import mujoco
import numpy as np
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)

from apf_mj.record.topic_table import WORLD_FRAME

if TYPE_CHECKING:
    from apf_mj.model.world import Obstacle
    from apf_mj.record.scenario import RecordedScenario

ARROW_HEIGHT = 0.25
"""Height of the force arrows above the ground [m]."""
ARROW_LENGTH = 1.0
"""Longest force arrow [m]; a force of k d (the largest pull) draws 0.76 of it."""


def _vec(x: float, y: float, z: float = 0.0) -> Vector3:
    return Vector3(x=float(x), y=float(y), z=float(z))


def _quat(wxyz: np.ndarray) -> Quaternion:
    return Quaternion(x=float(wxyz[1]), y=float(wxyz[2]), z=float(wxyz[3]), w=float(wxyz[0]))


def _color(r: float, g: float, b: float, a: float = 1.0) -> Color:
    return Color(r=float(r), g=float(g), b=float(b), a=float(a))


IDENTITY = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
ORIGIN = Pose(position=Vector3(x=0.0, y=0.0, z=0.0), orientation=IDENTITY)
ATTRACTIVE_COLOR = _color(0.2, 0.8, 0.2)
REPULSIVE_COLOR = _color(0.9, 0.2, 0.2)
TOTAL_COLOR = _color(0.2, 0.4, 1.0)
FORCE_COLORS = (ATTRACTIVE_COLOR, REPULSIVE_COLOR, TOTAL_COLOR)
"""The arrows of ``/apf/forces``, in order: attraction, repulsion, resultant."""


class ScenePrimitives(TypedDict, total=False):
    """Primitives of a ``SceneEntity``, keyed by its field."""

    cubes: list[CubePrimitive]
    spheres: list[SpherePrimitive]
    cylinders: list[CylinderPrimitive]


def obstacle_primitive(obstacle: Obstacle, rgba: np.ndarray) -> ScenePrimitives:
    """The Foxglove primitive drawing an obstacle, keyed by its SceneEntity field.

    Boxes become cubes and cylinders cylinders; other geoms become the nearest primitive:
    spheres and ellipsoids a sphere, capsules a cylinder of their full length, anything else
    the cube of its bounding box. Sizes are full extents [m].
    """
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, obstacle.rot.reshape(-1))
    pose = Pose(position=_vec(*obstacle.pos), orientation=_quat(quat))
    color = _color(*rgba)
    s = obstacle.size
    if obstacle.kind == "cylinder":
        return {"cylinders": [CylinderPrimitive(pose=pose, size=_vec(2 * s[0], 2 * s[0], 2 * s[1]),
                                                bottom_scale=1.0, top_scale=1.0, color=color)]}
    if obstacle.kind == "capsule":
        return {"cylinders": [CylinderPrimitive(
            pose=pose, size=_vec(2 * s[0], 2 * s[0], 2 * (s[1] + s[0])),
            bottom_scale=1.0, top_scale=1.0, color=color)]}
    if obstacle.kind == "sphere":
        return {"spheres": [SpherePrimitive(pose=pose, size=_vec(*(2 * s[[0, 0, 0]])),
                                            color=color)]}
    if obstacle.kind == "ellipsoid":
        return {"spheres": [SpherePrimitive(pose=pose, size=_vec(*(2 * s)), color=color)]}
    if obstacle.kind == "box":
        return {"cubes": [CubePrimitive(pose=pose, size=_vec(*(2 * s)), color=color)]}
    centre = obstacle.pos + obstacle.rot @ obstacle.aabb[:3]
    pose = Pose(position=_vec(*centre), orientation=_quat(quat))
    return {"cubes": [CubePrimitive(pose=pose, size=_vec(*(2 * obstacle.aabb[3:])), color=color)]}


def obstacles_update(scenario: RecordedScenario, goal: Sequence[float] | np.ndarray,
                     timestamp: Timestamp) -> SceneUpdate:
    """``/scene/obstacles``: every obstacle of ``scenario`` in its colour, and the goal (2,) [m].

    The goal is a sphere with a ``goal`` label above it.
    """
    entities = [
        SceneEntity(timestamp=timestamp, frame_id=WORLD_FRAME, id=f"obstacle/{o.name}",
                    **obstacle_primitive(o, rgba))
        for o, rgba in zip(scenario.obstacles, scenario.obstacle_rgba, strict=True)
    ]
    goal_pose = Pose(position=_vec(goal[0], goal[1], 0.05), orientation=IDENTITY)
    entities.append(SceneEntity(
        timestamp=timestamp, frame_id=WORLD_FRAME, id="goal",
        spheres=[SpherePrimitive(pose=goal_pose, size=_vec(0.3, 0.3, 0.3),
                                 color=_color(0.1, 0.9, 0.1, 0.8))],
        texts=[TextPrimitive(pose=Pose(position=_vec(goal[0], goal[1], 0.5),
                                       orientation=IDENTITY),
                             billboard=True, font_size=14.0, scale_invariant=True,
                             color=_color(1, 1, 1), text="goal")],
    ))
    return SceneUpdate(entities=entities)


def trail_update(points: Sequence[Point3], timestamp: Timestamp) -> SceneUpdate:
    """``/scene/path``: the trail through ``points`` [m], one orange line strip."""
    line = LinePrimitive(
        type=LinePrimitiveLineType.LineStrip,
        pose=Pose(position=_vec(0, 0, 0), orientation=IDENTITY),
        thickness=0.04, scale_invariant=False, points=list(points),
        color=_color(1.0, 0.6, 0.0),
    )
    return SceneUpdate(entities=[SceneEntity(
        timestamp=timestamp, frame_id=WORLD_FRAME, id="path", lines=[line])])


def forces_message(values: Sequence[float], timestamp: Timestamp) -> SceneUpdate:
    """``/apf/forces`` from its 14 numbers.

    They are the arrows' origin (x, y) [m], then for each arrow of :data:`FORCE_COLORS` its
    heading as a quaternion (z, w) and its shaft and head lengths [m] (:func:`arrow_numbers`).
    """
    origin = Vector3(x=values[0], y=values[1], z=ARROW_HEIGHT)
    arrows = [ArrowPrimitive(
        pose=Pose(position=origin, orientation=Quaternion(x=0.0, y=0.0, z=values[2 + 4 * i],
                                                          w=values[3 + 4 * i])),
        shaft_length=values[4 + 4 * i], shaft_diameter=0.03,
        head_length=values[5 + 4 * i], head_diameter=0.08, color=color)
        for i, color in enumerate(FORCE_COLORS)]
    return SceneUpdate(entities=[SceneEntity(
        timestamp=timestamp, frame_id=WORLD_FRAME, id="forces", arrows=arrows)])


def arrow_numbers(fx: float, fy: float, scale: float) -> tuple[float, float, float, float]:
    """A force arrow's heading (quaternion z, w) and shaft and head lengths [m].

    The arrow points along the force (``fx``, ``fy``) [N]; it is :data:`ARROW_LENGTH` long at
    most, ``tanh(|f| / scale)`` of it.
    """
    length = ARROW_LENGTH * math.tanh(math.hypot(fx, fy) / scale)
    half = 0.5 * math.atan2(fy, fx)
    return math.sin(half), math.cos(half), 0.75 * length, 0.25 * length
