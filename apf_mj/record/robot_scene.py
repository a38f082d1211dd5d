"""The robot itself for Foxglove: its geoms as a scene, its moving bodies as frames.

Read once from the compiled model by the robot's body and geom ids, so any robot file that meets
the robot contract (:mod:`apf_mj.model.robot`) is drawn. The root body is ``base_link``; every
other body of the robot gets a frame of its own name (``left_wheel``, ``front_left_wheel``...),
whose transform from its parent body's frame is published on ``/tf`` at every update: a wheel's
frame turns with its joint, so the wheels roll in a replay.

Drawn are the geoms MuJoCo's viewer shows by default and the collision group, groups 0-3, with an
alpha above zero; groups 4 and up are helpers (the footprint, a bumper) and are not drawn.
Boxes, spheres, ellipsoids and cylinders keep their shape; a capsule is a cylinder with a sphere
at each end; a mesh or height field is drawn as its bounding box, and its entity says so in its
metadata (``note``); planes are not drawn.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import mujoco
import numpy as np
from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    KeyValuePair,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

from apf_mj.model.robot import Robot

BASE_FRAME = "base_link"
DRAWN_GROUPS = (0, 1, 2, 3)
"""Geom groups drawn: MuJoCo's default visible groups 0-2 and the collision group 3."""
RESERVED_FRAMES = ("world", BASE_FRAME, "laser")
"""Frames the run publishes itself; a body of one of these names is published as ``body/NAME``."""

_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], dtype=np.float32)
_Vec3 = tuple[float, float, float]
_Vec4 = tuple[float, float, float, float]


@dataclass(frozen=True)
class Part:
    """One drawn geom, in the frame of its body.

    Attributes:
        frame: The frame it is drawn in.
        kind: ``box``, ``sphere``, ``ellipsoid``, ``cylinder``, ``capsule`` or ``bounds``.
        name: The geom's name, without the robot's prefix, or ``geom N``.
        pos: Centre in the frame [m].
        quat: Orientation in the frame (w, x, y, z).
        size: Full extents along the geom's axes (x, y, z) [m]; for a capsule, the diameter twice
            and the length between its end centres.
        rgba: Colour, each in [0, 1].
    """

    frame: str
    kind: str
    name: str
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    size: tuple[float, float, float]
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class Link:
    """A body of the robot below the root, published as a frame of its own.

    Attributes:
        body: Its body id.
        parent_body: Its parent's body id.
        frame: Its frame name.
        parent_frame: Its parent's frame name.
    """

    body: int
    parent_body: int
    frame: str
    parent_frame: str


@dataclass(frozen=True)
class RobotScene:
    """The robot's drawable parts and moving frames, read once from the compiled model.

    Attributes:
        parts: Every drawn geom.
        links: Every body below the root, parents before children.
        notes: What could not be drawn in its true shape, one line each.
    """

    parts: tuple[Part, ...]
    links: tuple[Link, ...]
    notes: tuple[str, ...]

    @classmethod
    def from_model(cls, model: mujoco.MjModel, robot: Robot) -> RobotScene:
        """Read the robot's geoms and bodies from ``model``."""
        frames = {robot.body: BASE_FRAME}
        links = []
        for body in sorted(int(b) for b in robot.bodies):
            if body == robot.body:
                continue
            name = _strip(model.body(body).name, robot.prefix) or f"body_{body}"
            frames[body] = f"body/{name}" if name in RESERVED_FRAMES else name
            parent = int(model.body_parentid[body])
            links.append(Link(body, parent, frames[body], frames.get(parent, BASE_FRAME)))
        parts, notes = [], []
        for g in (int(g) for g in robot.geoms):
            if g == robot.footprint or int(model.geom_group[g]) not in DRAWN_GROUPS:
                continue
            part = _part(model, g, frames[int(model.geom_bodyid[g])], robot.prefix)
            if part is None:
                continue
            if part.kind == "bounds":
                notes.append(f"geom {part.name!r} ({_type_name(model, g)}) is drawn as its "
                             "bounding box")
            if part.rgba[3] > 0:
                parts.append(part)
        return cls(tuple(parts), tuple(links), tuple(notes))

    def namespaced(self, namespace: str) -> RobotScene:
        """The same scene with every frame under ``namespace`` (``r1/base_link``).

        For a robot of several in one world (:mod:`~apf_mj.record.fleet_recorder`).
        """
        def under(frame: str) -> str:
            return f"{namespace}/{frame}"

        return RobotScene(
            tuple(dataclasses.replace(p, frame=under(p.frame)) for p in self.parts),
            tuple(dataclasses.replace(k, frame=under(k.frame), parent_frame=under(
                k.parent_frame)) for k in self.links), self.notes)

    def update(self, timestamp: Timestamp) -> SceneUpdate:
        """The robot's geoms, one entity per frame, locked to their frames."""
        by_frame: dict[str, dict[str, list]] = {}
        for part in self.parts:
            fields = by_frame.setdefault(part.frame, {"cubes": [], "spheres": [],
                                                      "cylinders": []})
            for key, primitive in _primitives(part):
                fields[key].append(primitive)
        notes = [KeyValuePair(key="note", value=n) for n in self.notes]
        entities = [
            SceneEntity(timestamp=timestamp, frame_id=frame, id=f"robot/{frame}",
                        frame_locked=True, metadata=notes if frame == BASE_FRAME else [],
                        cubes=fields["cubes"], spheres=fields["spheres"],
                        cylinders=fields["cylinders"])
            for frame, fields in by_frame.items()
        ]
        return SceneUpdate(entities=entities)

    @functools.cached_property
    def bodies(self) -> np.ndarray:
        """Each link's body id and its parent's, (2L,): bodies first, then parents."""
        return np.array([link.body for link in self.links]
                        + [link.parent_body for link in self.links], dtype=np.intp)

    def transforms(self, data: mujoco.MjData, timestamp: Timestamp) -> list[FrameTransform]:
        """Each link's pose in its parent's frame now, from the bodies' poses in ``data``."""
        ids = self.bodies
        return self.transforms_of(data.xpos[ids].ravel().tolist(),
                                  data.xmat[ids].ravel().tolist(),
                                  data.xquat[ids].ravel().tolist(), timestamp)

    def transforms_of(self, xpos: Sequence[float], xmat: Sequence[float],
                      xquat: Sequence[float], timestamp: Timestamp) -> list[FrameTransform]:
        """Each link's pose in its parent's frame, from the poses of :attr:`bodies`.

        ``xpos``, ``xmat`` and ``xquat`` are as :meth:`link_poses` takes them.
        """
        return self.transforms_from(self.link_poses(xpos, xmat, xquat), timestamp)

    def transforms_from(self, poses: Sequence[float], timestamp: Timestamp
                        ) -> list[FrameTransform]:
        """The links' frame transforms from their :meth:`link_poses`."""
        return [FrameTransform(
            timestamp=timestamp, parent_frame_id=link.parent_frame, child_frame_id=link.frame,
            translation=Vector3(x=poses[7 * k], y=poses[7 * k + 1], z=poses[7 * k + 2]),
            rotation=Quaternion(x=poses[7 * k + 3], y=poses[7 * k + 4], z=poses[7 * k + 5],
                                w=poses[7 * k + 6]))
            for k, link in enumerate(self.links)]

    def link_poses(self, xpos: Sequence[float], xmat: Sequence[float],
                   xquat: Sequence[float]) -> list[float]:
        """Each link's pose in its parent's frame: 7 numbers a link (x, y, z [m]; x, y, z, w).

        ``xpos``, ``xmat`` (row-major) and ``xquat`` (w, x, y, z) hold the poses in the world of
        :attr:`bodies`, flat, in its order: 3, 9 and 4 numbers a body. The offset is
        ``R_parent^T (p - p_parent)`` and the rotation ``conj(q_parent) q`` (as
        ``mju_negQuat`` and ``mju_mulQuat`` give it), in plain floats: for a few links, faster
        than any NumPy call.
        """
        count = len(self.links)
        result: list[float] = []
        for k in range(count):
            p, q = 3 * (count + k), 4 * (count + k)
            x, y, z = xpos[3 * k:3 * k + 3]
            dx, dy, dz = x - xpos[p], y - xpos[p + 1], z - xpos[p + 2]
            r = xmat[9 * (count + k):9 * (count + k) + 9]  # row-major R_parent
            a0, a1, a2, a3 = xquat[q:q + 4]
            a1, a2, a3 = -a1, -a2, -a3
            b0, b1, b2, b3 = xquat[4 * k:4 * k + 4]
            result += (r[0] * dx + r[3] * dy + r[6] * dz,
                       r[1] * dx + r[4] * dy + r[7] * dz,
                       r[2] * dx + r[5] * dy + r[8] * dz,
                       a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
                       a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
                       a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
                       a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3)
        return result


def _strip(name: str, prefix: str) -> str:
    return name[len(prefix):] if prefix and name.startswith(prefix) else name


def _type_name(model: mujoco.MjModel, g: int) -> str:
    return mujoco.mjtGeom(int(model.geom_type[g])).name.removeprefix("mjGEOM_").lower()


def _part(model: mujoco.MjModel, g: int, frame: str, prefix: str) -> Part | None:
    kind = _type_name(model, g)
    if kind == "plane":
        return None
    s = model.geom_size[g]
    pos, quat = model.geom_pos[g].copy(), model.geom_quat[g].copy()
    if kind == "box":
        size = 2 * s
    elif kind == "sphere":
        size = 2 * s[[0, 0, 0]]
    elif kind == "ellipsoid":
        size = 2 * s
    elif kind in ("cylinder", "capsule"):
        size = np.array([2 * s[0], 2 * s[0], 2 * s[1]])
    else:  # mesh, hfield, sdf: the geom's bounding box in its own frame
        aabb = model.geom_aabb[g]
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        pos = pos + rot.reshape(3, 3) @ aabb[:3]
        size, kind = 2 * aabb[3:], "bounds"
    rgba = model.geom_rgba[g]
    matid = int(model.geom_matid[g])
    if matid >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        rgba = model.mat_rgba[matid]
    name = _strip(model.geom(g).name, prefix) or f"geom {g}"
    return Part(frame, kind, name, cast(_Vec3, tuple(float(v) for v in pos)),
                cast(_Vec4, tuple(float(v) for v in quat)),
                cast(_Vec3, tuple(float(v) for v in size)),
                cast(_Vec4, tuple(float(v) for v in rgba)))


def _vec(x: float, y: float, z: float) -> Vector3:
    return Vector3(x=float(x), y=float(y), z=float(z))


def _quat(wxyz) -> Quaternion:
    return Quaternion(x=float(wxyz[1]), y=float(wxyz[2]), z=float(wxyz[3]), w=float(wxyz[0]))


def _primitives(part: Part) -> list[tuple[str, object]]:
    pose = Pose(position=_vec(*part.pos), orientation=_quat(part.quat))
    color = Color(r=part.rgba[0], g=part.rgba[1], b=part.rgba[2], a=part.rgba[3])
    size = _vec(*part.size)
    if part.kind in ("box", "bounds"):
        return [("cubes", CubePrimitive(pose=pose, size=size, color=color))]
    if part.kind in ("sphere", "ellipsoid"):
        return [("spheres", SpherePrimitive(pose=pose, size=size, color=color))]
    cylinder = ("cylinders", CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0,
                                               top_scale=1.0, color=color))
    if part.kind == "cylinder":
        return [cylinder]
    # A capsule: its cylinder and a sphere on each end, along the geom's z axis.
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.array(part.quat))
    axis = rot.reshape(3, 3)[:, 2] * 0.5 * part.size[2]
    ball = _vec(part.size[0], part.size[0], part.size[0])
    ends = [("spheres", SpherePrimitive(
        pose=Pose(position=_vec(*(np.array(part.pos) + sign * axis)), orientation=_quat(part.quat)),
        size=ball, color=color)) for sign in (-1.0, 1.0)]
    return [cylinder, *ends]


__all__ = ["Link", "Part", "RobotScene"]
