"""A run's protobuf messages of a fixed shape, and the encoders the publisher writes them with.

``/tf``, ``/robot/pose``, ``/scan`` and ``/apf/forces`` have the same fields at every update,
and ``/scene/obstacles`` at every republication; only their numbers and their time change.
Each is made by a build from its numbers (:func:`frames_message`, :func:`pose_message`,
:func:`scan_message`, :func:`~apf_mj.record.scene.forces_message`, and the world's
:func:`~apf_mj.record.scene.obstacles_update` from the goal), and :class:`UpdateEncoders`
holds the :class:`~apf_mj.record.templates.Encoder` of each: the publisher hands it the numbers
and the time and logs the bytes, whichever way they are encoded (templates of the SDK's
encoding, :class:`~apf_mj.record.templates.MessageTemplate`, by default).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

from foxglove.messages import (
    FrameTransform,
    FrameTransforms,
    LaserScan,
    Pose,
    PoseInFrame,
    Quaternion,
    Timestamp,
    Vector3,
)

from apf_mj.record.robot_scene import RobotScene
from apf_mj.record.scenario import RecordedScenario
from apf_mj.record.scene import IDENTITY, ORIGIN, forces_message, obstacles_update
from apf_mj.record.templates import Encoder, EncoderType, MessageTemplate
from apf_mj.record.topic_table import BASE_FRAME, SCAN_FRAME, WORLD_FRAME


def pose_message(values: Sequence[float], timestamp: Timestamp) -> PoseInFrame:
    """``/robot/pose`` from its 7 numbers: position (x, y, z) [m], orientation (x, y, z, w)."""
    x, y, z, qx, qy, qz, qw = values
    return PoseInFrame(timestamp=timestamp, frame_id=WORLD_FRAME,
                       pose=Pose(position=Vector3(x=x, y=y, z=z),
                                 orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)))


def scan_message(values: Sequence[float], timestamp: Timestamp, angles: tuple[float, float],
                 frame_id: str = SCAN_FRAME) -> LaserScan:
    """``/scan`` from its ranges [m], by bearing from ``angles`` (first, last) [rad].

    The scan is in ``frame_id``: the laser's frame, or a robot's of several (``r1/laser``).
    """
    return LaserScan(timestamp=timestamp, frame_id=frame_id, pose=ORIGIN,
                     start_angle=angles[0], end_angle=angles[1], ranges=list(values))


def frames_message(values: Sequence[float], timestamp: Timestamp, laser: Vector3,
                   scene: RobotScene) -> FrameTransforms:
    """``/tf`` from the base's pose and each link's (7 numbers each, as :func:`pose_message`).

    The frames are ``world -> base_link`` at the base's pose, ``base_link -> laser`` at
    ``laser`` [m], and each link of ``scene`` in its parent's frame
    (:meth:`~apf_mj.record.robot_scene.RobotScene.link_poses`).
    """
    x, y, z, qx, qy, qz, qw = values[:7]
    return FrameTransforms(transforms=[
        FrameTransform(timestamp=timestamp, parent_frame_id=WORLD_FRAME,
                       child_frame_id=BASE_FRAME, translation=Vector3(x=x, y=y, z=z),
                       rotation=Quaternion(x=qx, y=qy, z=qz, w=qw)),
        FrameTransform(timestamp=timestamp, parent_frame_id=BASE_FRAME,
                       child_frame_id=SCAN_FRAME, translation=laser, rotation=IDENTITY),
        *scene.transforms_from(values[7:], timestamp)])


@dataclass(frozen=True)
class UpdateEncoders:
    """The encoders of one run's fixed-shape messages, one a topic.

    Attributes:
        frames: ``/tf`` from the base's pose and each link's, 7 numbers each
            (:func:`frames_message`).
        pose: ``/robot/pose`` from its 7 numbers (:func:`pose_message`).
        scan: ``/scan`` from its ranges, one a ray (:func:`scan_message`).
        forces: ``/apf/forces`` from its 14 numbers
            (:func:`~apf_mj.record.scene.forces_message`).
        obstacles: ``/scene/obstacles`` from the goal's 2 numbers (x, y) [m]
            (:func:`~apf_mj.record.scene.obstacles_update`).
    """

    frames: Encoder
    pose: Encoder
    scan: Encoder
    forces: Encoder
    obstacles: Encoder

    @classmethod
    def of(cls, scenario: RecordedScenario, encoder: EncoderType = MessageTemplate
           ) -> UpdateEncoders:
        """The encoders of a run's messages: its robot's laser and links, its obstacles.

        Args:
            scenario: The run's world and robot: the laser frame's origin in ``base_link``,
                the rays' bearings, the links (each a frame on ``/tf``) and the obstacles.
            encoder: How each is encoded: :class:`~apf_mj.record.templates.MessageTemplate`
                or :class:`~apf_mj.record.templates.SdkEncoder`.
        """
        robot, scene = scenario.robot, scenario.robot_scene
        x, y, z = robot.ray_origin
        origin = Vector3(x=float(x), y=float(y), z=float(z))
        frames = functools.partial(frames_message, laser=origin, scene=scene)
        bearings = robot.ray_bearings
        scan = functools.partial(scan_message,
                                 angles=(float(bearings[0]), float(bearings[-1])))
        obstacles = functools.partial(obstacles_update, scenario)
        return cls(encoder(frames, 7 * (1 + len(scene.links))), encoder(pose_message, 7),
                   encoder(scan, len(bearings)), encoder(forces_message, 14),
                   encoder(obstacles, 2))
