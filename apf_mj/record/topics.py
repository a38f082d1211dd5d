"""What a run publishes for Foxglove: topics, schemas and the messages built from each update.

:class:`Publisher` is a run observer. It logs every controller update to the channels of a
``foxglove.Context``; whatever sinks are attached to that context (an MCAP file, a live WebSocket
server) receive the messages. Timestamps and log times are simulation time, so the same run gives
the same messages.

| topic | schema | rate |
| --- | --- | --- |
| ``/tf`` | ``foxglove.FrameTransforms``: ``world -> base_link -> laser``, bodies | every update |
| ``/robot/pose`` | ``foxglove.PoseInFrame`` in ``world`` | every update |
| ``/scan`` | ``foxglove.LaserScan`` in ``laser``, no-hit beams as +inf | every update |
| ``/apf/forces`` | ``foxglove.SceneUpdate``: attraction, repulsion, resultant | every update |
| ``/apf/state`` | JSON ``apf_mj.ApfState`` | every update |
| ``/wheels`` | JSON ``apf_mj.Wheels`` | every update |
| ``/scene/obstacles`` | ``foxglove.SceneUpdate``: obstacles and goal | at start, then every 1 s |
| ``/scene/robot`` | ``foxglove.SceneUpdate``: the robot's geoms, in its frames | as the obstacles |
| ``/scene/path`` | ``foxglove.SceneUpdate``: the trail, <= 1000 points | 5 Hz and at the end |
| ``/log`` | ``foxglove.Log``: start, mode changes, the end | on events |
| ``/run/settings`` | JSON ``apf_mj.RunSettings``: world, robot, method, every setting | at start |

Every body of the robot below its root has a frame on ``/tf`` (``base_link -> left_wheel``...),
turning with its joint; ``/scene/robot`` draws the robot's geoms in those frames
(:mod:`~apf_mj.record.robot_scene`).

The start line, the settings and the two scenes are *latched*: :meth:`Publisher.republish` sends
the latest of one again, at its own time, for a live viewer that subscribes after the start.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import threading
from collections.abc import Sequence
from typing import Any, Protocol, TypedDict

import foxglove
import mujoco
import numpy as np
import orjson
from foxglove.channels import (
    LaserScanChannel,
    LogChannel,
    SceneUpdateChannel,
)
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    LaserScan,
    LinePrimitive,
    LinePrimitiveLineType,
    Log,
    LogLevel,
    Point3,
    Pose,
    PoseInFrame,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)

from apf_mj.model.robot import Robot
from apf_mj.model.world import Obstacle, Scenario
from apf_mj.nav.controller import Controller
from apf_mj.nav.drive import WheelSpeeds
from apf_mj.record.robot_scene import RobotScene
from apf_mj.record.scenario import RecordedScenario
from apf_mj.record.templates import MessageTemplate
from apf_mj.sim.loop import Outcome, RunConfig, StepInfo
from apf_mj.sim.sensing import ranges_of

WORLD_FRAME = "world"
BASE_FRAME = "base_link"
SCAN_FRAME = "laser"

SCENE_PERIOD = 1.0
"""Sim time between republications of the static scene [s]."""
PATH_PERIOD = 0.2
"""Sim time between updates of the trail [s]."""
PATH_STEP = 0.02
"""Distance the robot moves before the trail gets a new point, at first [m]."""
PATH_MAX_POINTS = 1000
"""Most points the trail keeps. Past it, every other point goes and the step doubles, so a run
of any length costs the same memory and the same bytes per trail update."""
ARROW_HEIGHT = 0.25
"""Height of the force arrows above the ground [m]."""
ARROW_LENGTH = 1.0
"""Longest force arrow [m]; a force of k d (the largest pull) draws 0.76 of it."""

TOPIC_SCHEMAS = {
    "/tf": "foxglove.FrameTransforms",
    "/robot/pose": "foxglove.PoseInFrame",
    "/scan": "foxglove.LaserScan",
    "/scene/obstacles": "foxglove.SceneUpdate",
    "/scene/robot": "foxglove.SceneUpdate",
    "/scene/path": "foxglove.SceneUpdate",
    "/apf/forces": "foxglove.SceneUpdate",
    "/apf/state": "apf_mj.ApfState",
    "/wheels": "apf_mj.Wheels",
    "/log": "foxglove.Log",
    "/run/settings": "apf_mj.RunSettings",
}
"""Every topic a run publishes and its schema name."""

_VECTOR = {
    "type": "object",
    "properties": {"x": {"type": "number"}, "y": {"type": "number"},
                   "norm": {"type": "number"}},
}
STATE_SCHEMA = {
    "title": "apf_mj.ApfState",
    "description": "Potential-field state at one controller update. Forces in N (nominal), "
                   "distances in m, time in s.",
    "type": "object",
    "properties": {
        "time": {"type": "number"},
        "mode": {"type": "string"},
        "method": {"type": "string"},
        "attractive": _VECTOR,
        "repulsive": _VECTOR,
        "total": _VECTOR,
        "goal_distance": {"type": "number"},
        "clearance": {"type": ["number", "null"], "description": "exact, null if no obstacle"},
        "obstacles": {"type": "integer", "description": "obstacles sensed"},
    },
}
SETTINGS_SCHEMA = {
    "title": "apf_mj.RunSettings",
    "description": "What a run is: its world, robot, start and goal, its method and every "
                   "setting of the field (params), the drive (heading, drive), the safety layer "
                   "and the run (config). Distances in m, angles in rad, times in s.",
    "type": "object",
    "properties": {
        "world": {"type": "string"},
        "world_file": {"type": "string"},
        "robot_file": {"type": "string"},
        "method": {"type": "string"},
        "start": {"type": "object", "properties": {"x": {"type": "number"},
                                                   "y": {"type": "number"},
                                                   "yaw": {"type": "number"}}},
        "goal": {"type": "object", "properties": {"x": {"type": "number"},
                                                  "y": {"type": "number"}}},
        "params": {"type": "object"},
        "heading": {"type": "object"},
        "drive": {"type": "object"},
        "safety": {"type": "object"},
        "config": {"type": "object"},
    },
}
LATCHED_TOPICS = ("/log", "/run/settings", "/scene/obstacles", "/scene/robot")
"""Topics whose latest message a late live viewer is sent again (for ``/log``, the start)."""

_WHEEL = {"type": "object", "properties": {"commanded": {"type": "number"},
                                           "measured": {"type": "number"}}}
WHEELS_SCHEMA = {
    "title": "apf_mj.Wheels",
    "description": "Wheel speeds in rad/s; v in m/s, omega in rad/s (commanded and measured).",
    "type": "object",
    "properties": {
        "time": {"type": "number"},
        "left": _WHEEL,
        "right": _WHEEL,
        "v": {"type": "number"},
        "omega": {"type": "number"},
        "v_measured": {"type": "number"},
        "omega_measured": {"type": "number"},
    },
}


def _json_channel(topic: str, schema: dict, context: foxglove.Context) -> foxglove.Channel:
    return foxglove.Channel(
        topic,
        schema=foxglove.Schema(name=schema["title"], encoding="jsonschema",
                               data=json.dumps(schema).encode()),
        message_encoding="json",
        context=context,
    )


def _protobuf_channel(topic: str, message: Any, context: foxglove.Context) -> foxglove.Channel:
    """A channel for the encoded messages of an SDK type: its schema, as its own channel has."""
    return foxglove.Channel(topic, schema=message.get_schema(), message_encoding="protobuf",
                            context=context)


def stamp(time: float) -> tuple[Timestamp, int]:
    """A Foxglove timestamp and MCAP log time [ns] for a simulation time [s]."""
    ns = round(time * 1e9)
    return Timestamp(ns // 1_000_000_000, ns % 1_000_000_000), ns


def state_json(time: float, mode: str, method: str, attractive: Sequence[float],
               repulsive: Sequence[float], goal_distance: float, clearance: float,
               obstacles: int) -> bytes:
    """An ``/apf/state`` message (:data:`STATE_SCHEMA`) as JSON; a number not finite is null.

    The forces (x, y) [N] come with their norms and the resultant; distances in m, time in s.
    """
    ax, ay = attractive
    rx, ry = repulsive
    tx, ty = ax + rx, ay + ry
    return orjson.dumps({
        "time": time, "mode": mode, "method": method,
        "attractive": {"x": ax, "y": ay, "norm": math.hypot(ax, ay)},
        "repulsive": {"x": rx, "y": ry, "norm": math.hypot(rx, ry)},
        "total": {"x": tx, "y": ty, "norm": math.hypot(tx, ty)},
        "goal_distance": goal_distance, "clearance": clearance, "obstacles": obstacles},
        option=orjson.OPT_SERIALIZE_NUMPY)


def wheels_json(time: float, commanded: Sequence[float], measured: Sequence[float],
                twist: Sequence[float], measured_twist: Sequence[float]) -> bytes:
    """A ``/wheels`` message (:data:`WHEELS_SCHEMA`) as JSON; a number not finite is null.

    Wheel speeds (left, right) [rad/s], commanded and measured, and the twists (v [m/s],
    omega [rad/s]) they make.
    """
    return orjson.dumps({
        "time": time, "left": {"commanded": commanded[0], "measured": measured[0]},
        "right": {"commanded": commanded[1], "measured": measured[1]},
        "v": twist[0], "omega": twist[1],
        "v_measured": measured_twist[0], "omega_measured": measured_twist[1]},
        option=orjson.OPT_SERIALIZE_NUMPY)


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


def pose_message(values: Sequence[float], timestamp: Timestamp) -> PoseInFrame:
    """``/robot/pose`` from its 7 numbers: position (x, y, z) [m], orientation (x, y, z, w)."""
    x, y, z, qx, qy, qz, qw = values
    return PoseInFrame(timestamp=timestamp, frame_id=WORLD_FRAME,
                       pose=Pose(position=Vector3(x=x, y=y, z=z),
                                 orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)))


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


_TIME, _GOAL_DISTANCE, _CLEARANCE, _OBSTACLES = 0, 1, 2, 3
_POSITION, _ATTRACTIVE, _REPULSIVE = slice(4, 6), slice(6, 8), slice(8, 10)
_WHEELS, _MEASURED, _TWIST, _GOAL = slice(10, 12), slice(12, 14), slice(14, 16), slice(16, 18)
_BASE_POSITION, _BASE_QUAT = slice(18, 21), slice(21, 25)
_FIXED = 25


@dataclasses.dataclass(frozen=True)
class UpdateLayout:
    """Where each number of an update sits in its record, one float64 row.

    The row holds what :meth:`Publisher.publish` builds the update's messages from: time [s],
    goal distance and clearance [m], the count of obstacles sensed, position (2) [m], the
    attractive and repulsive forces (2 each) [N, nominal], commanded and measured wheel speeds
    (2 each) [rad/s], the commanded twist (v [m/s], omega [rad/s]), the goal (2) [m], the base's
    position (3) [m] and quaternion (w, x, y, z); then the link bodies' positions, rotation
    matrices and quaternions (:attr:`RobotScene.bodies`, in order) and the rangefinders' raw
    readings. The mode travels beside the row, as text.

    Attributes:
        bodies: Bodies whose poses the row holds (the links' and their parents').
        rays: Rangefinders.
    """

    bodies: int
    rays: int

    @functools.cached_property
    def xpos(self) -> slice:
        """The bodies' positions, 3 each [m]."""
        return slice(_FIXED, _FIXED + 3 * self.bodies)

    @functools.cached_property
    def xmat(self) -> slice:
        """The bodies' rotation matrices, 9 each, row-major."""
        return slice(self.xpos.stop, self.xpos.stop + 9 * self.bodies)

    @functools.cached_property
    def xquat(self) -> slice:
        """The bodies' quaternions, 4 each (w, x, y, z)."""
        return slice(self.xmat.stop, self.xmat.stop + 4 * self.bodies)

    @functools.cached_property
    def raw_ranges(self) -> slice:
        """The rangefinders' readings as MuJoCo gives them [m]."""
        return slice(self.xquat.stop, self.xquat.stop + self.rays)

    @functools.cached_property
    def size(self) -> int:
        """Numbers in a row."""
        return self.raw_ranges.stop


class ScenePrimitives(TypedDict, total=False):
    """Primitives of a ``SceneEntity``, keyed by its field."""

    cubes: list[CubePrimitive]
    spheres: list[SpherePrimitive]
    cylinders: list[CylinderPrimitive]


class _Channel(Protocol):
    """A channel, typed or JSON, that a latched message is logged on again."""

    def log(self, message: Any, /, *, log_time: int | None = None) -> None: ...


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


class Capture:
    """Copies updates into the rows of a buffer, laid out as an :class:`UpdateLayout` says.

    A row and the mode are all :meth:`Publisher.publish` needs: a recording in another process
    (:mod:`~apf_mj.record.background`) is sent the rows. The views into each row are made once.

    Attributes:
        rows: The buffer, shape (n, layout size).
    """

    def __init__(self, robot: Robot, bodies: np.ndarray, layout: UpdateLayout, rows: int = 1
                 ) -> None:
        """A buffer of ``rows`` updates of ``robot``, with the poses of ``bodies``."""
        self.rows = np.zeros((rows, layout.size))
        self._body = robot.body
        self._bodies = np.ascontiguousarray(bodies, dtype=np.intp)
        self._adr = np.ascontiguousarray(robot.ray_adr, dtype=np.intp)
        self._views = [(row, row[layout.xpos].reshape(-1, 3), row[layout.xmat].reshape(-1, 9),
                        row[layout.xquat].reshape(-1, 4), row[layout.raw_ranges],
                        row[_BASE_POSITION], row[_BASE_QUAT])
                       for row in self.rows]
        self._data: tuple[mujoco.MjData, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None
        self._data = None

    def _arrays(self, data: mujoco.MjData
                ) -> tuple[mujoco.MjData, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``data``'s poses and sensor readings, as views made once per ``data``."""
        views = self._data
        if views is None or views[0] is not data:
            views = self._data = data, data.xpos, data.xmat, data.xquat, data.sensordata
        return views

    def __call__(self, info: StepInfo, k: int = 0) -> np.ndarray:
        """Copy what update ``info`` publishes into row ``k``; returns the row."""
        command = info.command
        field = command.field
        row = self._views[k][0]
        # One assignment of plain floats for the fixed part: far fewer NumPy calls than a
        # slice each, and the same float64 values.
        row[:_BASE_POSITION.start] = (
            info.time, info.goal_distance, info.clearance, len(info.percept.points),
            *info.position.tolist(), *field.attractive.tolist(), *field.repulsive.tolist(),
            *command.wheels, *info.measured, *command.twist, *info.goal.tolist())
        return self._poses(k, info.data)

    def _poses(self, k: int, data: mujoco.MjData) -> np.ndarray:
        """The poses and the raw scan of ``data`` into row ``k``; returns the row."""
        row, xpos, xmat, xquat, raw, base_position, base_quat = self._views[k]
        _, all_xpos, all_xmat, all_xquat, sensordata = self._arrays(data)
        body = self._body
        base_position[:], base_quat[:] = all_xpos[body], all_xquat[body]
        bodies = self._bodies
        if len(bodies):
            all_xpos.take(bodies, axis=0, out=xpos)
            all_xmat.take(bodies, axis=0, out=xmat)
            all_xquat.take(bodies, axis=0, out=xquat)
        sensordata.take(self._adr, out=raw)
        return row


class Publisher:
    """Publishes a run's streams to the channels of a Foxglove context."""

    def __init__(self, context: foxglove.Context) -> None:
        """Create the channels in ``context``; sinks attached to it receive the messages."""
        self.context = context  # the channels close when their context is dropped
        # The frames, the pose and the forces go out as the SDK's encoding, made from templates
        # (templates.py); the channels are those of their SDK types, schema and all.
        self._tf = _protobuf_channel("/tf", FrameTransforms, context)
        self._pose = _protobuf_channel("/robot/pose", PoseInFrame, context)
        self._scan = LaserScanChannel("/scan", context=context)
        self._obstacles = SceneUpdateChannel("/scene/obstacles", context=context)
        self._robot = SceneUpdateChannel("/scene/robot", context=context)
        self._path = SceneUpdateChannel("/scene/path", context=context)
        self._forces = _protobuf_channel("/apf/forces", SceneUpdate, context)
        self._state = _json_channel("/apf/state", STATE_SCHEMA, context)
        self._wheels = _json_channel("/wheels", WHEELS_SCHEMA, context)
        self._log = LogChannel("/log", context=context)
        self._settings = _json_channel("/run/settings", SETTINGS_SCHEMA, context)
        self._lock = threading.Lock()
        self._latched: dict[str, tuple[_Channel, Any, int]] = {}

    # --- observer ---------------------------------------------------------------------

    def on_start(self, scenario: Scenario | RecordedScenario, controller: Controller,
                 config: RunConfig) -> None:
        """Remember the scene and announce the run."""
        if isinstance(scenario, Scenario):
            scenario = RecordedScenario.of(scenario)
        self._scenario = scenario
        self._goal = np.array(scenario.goal, dtype=float)
        self._goal_values = self._goal.tolist()
        self._cutoffs = np.asarray(scenario.robot.ray_cutoff, dtype=float)
        self._controller = controller
        robot = scenario.robot
        self._force_scale = controller.params.k * controller.params.d
        bearings = robot.ray_bearings
        self._scan_angles = (float(bearings[0]), float(bearings[-1]))
        laser = _vec(*robot.ray_origin)
        self._robot_scene = scenario.robot_scene
        self.layout = UpdateLayout(len(self._robot_scene.bodies), len(robot.ray_adr))
        self._capture = Capture(robot, self._robot_scene.bodies, self.layout)
        scene = self._robot_scene
        self._frames = MessageTemplate(functools.partial(frames_message, laser=laser,
                                                         scene=scene),
                                       7 * (1 + len(scene.links)))
        self._pose_template = MessageTemplate(pose_message, 7)
        self._forces_template = MessageTemplate(forces_message, 14)
        self._scene_due = 0.0
        self._path_due = 0.0
        self._trail: list[Point3] = []
        self._trail_xy: list[tuple[float, float]] = []
        self._trail_step = PATH_STEP
        self._trail_end: tuple[float, float] | None = None
        self._mode: str | None = None
        self._last_time = 0.0
        with self._lock:
            self._latched.clear()
        s = scenario.start
        start = self.log(0.0, LogLevel.Info,
                         f"start: world {scenario.name}, method {controller.method}, "
                         f"{config.perception} perception, start ({s.x:g}, {s.y:g}, "
                         f"yaw {s.yaw:.3f}), goal ({scenario.goal[0]:g}, {scenario.goal[1]:g})"
                         + "".join(f"; {note}" for note in self._robot_scene.notes))
        settings = run_settings(scenario, controller, config)
        self._settings.log(settings, log_time=0)
        with self._lock:
            self._latched["/log"] = (self._log, start, 0)
            self._latched["/run/settings"] = (self._settings, settings, 0)

    def on_step(self, info: StepInfo) -> None:
        """Publish one controller update."""
        row = self._capture(info)
        self.publish(row.tolist(), info.command.mode, self.ranges_of(row[None])[0])

    def ranges_of(self, rows: np.ndarray) -> list[list[float]]:
        """The scans of :class:`Capture` rows, (n, layout size): no-hit beams as +inf [m]."""
        return ranges_of(rows[:, self.layout.raw_ranges], self._cutoffs).tolist()

    def publish(self, values: list[float], mode: str, ranges: list[float]) -> None:
        """Publish one controller update from its :class:`Capture` row, ``mode`` and scan.

        ``values`` is the row as plain floats (``row.tolist()``), cheaper to read one by one
        than NumPy's; ``ranges`` its scan (:meth:`ranges_of`, made for many rows at once).
        """
        time = values[_TIME]
        ts, ns = stamp(time)
        self._last_time = time
        x, y, z = values[_BASE_POSITION]
        w, qx, qy, qz = values[_BASE_QUAT]
        pose = [x, y, z, qx, qy, qz, w]
        self._publish_tf(values, pose, ts, ns)
        self._publish_pose(pose, ts, ns)
        self._publish_scan(ranges, ts, ns)
        self._publish_forces(values, ts, ns)
        self._publish_json(values, mode, ns)
        self._extend_trail(values[_POSITION])
        goal = values[_GOAL]
        moved = goal != self._goal_values
        if moved:
            self._goal, self._goal_values = np.array(goal, dtype=float), goal
        if time >= self._scene_due or moved:
            self._publish_scene(ts, ns)
            if time >= self._scene_due:
                self._scene_due += SCENE_PERIOD
        if time >= self._path_due:
            self._publish_path(ts, ns)
            self._path_due += PATH_PERIOD
        if mode != self._mode:
            if self._mode is not None:
                self.log(time, LogLevel.Info, f"mode: {self._mode} -> {mode}")
            self._mode = mode

    def on_end(self, outcome: Outcome) -> None:
        """Publish the final trail and the end of the run."""
        ts, ns = stamp(self._last_time)
        self._publish_path(ts, ns)
        level = LogLevel.Info if outcome.reached else LogLevel.Warning
        detail = f" ({outcome.detail})" if outcome.detail else ""
        self.log(self._last_time, level,
                 f"end: {outcome.status}{detail} after {outcome.sim_time:.2f} s, "
                 f"{outcome.iterations} updates, path {outcome.path_length:.2f} m, "
                 f"final distance {outcome.final_distance:.3f} m")

    # --- messages ---------------------------------------------------------------------

    def log(self, time: float, level: LogLevel, message: str) -> Log:
        """Publish a line on ``/log`` at simulation time ``time`` [s]; returns the message."""
        ts, ns = stamp(time)
        line = Log(timestamp=ts, level=level, message=message, name="apf_mj")
        self._log.log(line, log_time=ns)
        return line

    def republish(self, topic: str) -> bool:
        """Send the latest message of a latched topic again, at its own time, to every sink.

        For a live viewer that subscribes after the start (any thread may call it). An MCAP file
        recording at the same time gets the copy too: the same message at the same time.

        Returns:
            Whether there was a message to send.
        """
        with self._lock:
            latched = self._latched.get(topic)
        if latched is None:
            return False
        channel, message, ns = latched
        channel.log(message, log_time=ns)
        return True

    def _publish_tf(self, values: list[float], pose: list[float], ts: Timestamp, ns: int
                    ) -> None:
        """The frames: the robot's base at ``pose`` (x, y, z, qx, qy, qz, qw); the laser; links."""
        layout = self.layout
        links = self._robot_scene.link_poses(values[layout.xpos], values[layout.xmat],
                                             values[layout.xquat])
        self._tf.log(self._frames.encode(pose + links, ts), log_time=ns)

    def _publish_pose(self, pose: list[float], ts: Timestamp, ns: int) -> None:
        self._pose.log(self._pose_template.encode(pose, ts), log_time=ns)

    def _publish_scan(self, ranges: list[float], ts: Timestamp, ns: int) -> None:
        self._scan.log(LaserScan(
            timestamp=ts, frame_id=SCAN_FRAME, pose=ORIGIN, start_angle=self._scan_angles[0],
            end_angle=self._scan_angles[1], ranges=ranges), log_time=ns)

    def _publish_forces(self, values: list[float], ts: Timestamp, ns: int) -> None:
        (ax, ay), (rx, ry) = values[_ATTRACTIVE], values[_REPULSIVE]
        scale = self._force_scale
        numbers = [*values[_POSITION], *arrow_numbers(ax, ay, scale),
                   *arrow_numbers(rx, ry, scale), *arrow_numbers(ax + rx, ay + ry, scale)]
        self._forces.log(self._forces_template.encode(numbers, ts), log_time=ns)

    def _publish_json(self, values: list[float], mode: str, ns: int) -> None:
        # orjson: the same numbers as json.dumps gives (the shortest text that reads back
        # exactly), non-finite ones as null, at a fifth of the cost.
        time = values[_TIME]
        measured = values[_MEASURED]
        self._state.log(state_json(time, mode, self._controller.method, values[_ATTRACTIVE],
                                   values[_REPULSIVE], values[_GOAL_DISTANCE],
                                   values[_CLEARANCE], int(values[_OBSTACLES])), log_time=ns)
        twist = self._scenario.robot.drive.twist(WheelSpeeds(*measured))
        self._wheels.log(wheels_json(time, values[_WHEELS], measured, values[_TWIST],
                                     (twist.v, twist.omega)), log_time=ns)

    def _extend_trail(self, position: Sequence[float]) -> None:
        x, y = position
        end = self._trail_end
        if end is not None and math.hypot(x - end[0], y - end[1]) < self._trail_step:
            return
        self._trail_end = (x, y)
        self._trail.append(Point3(x=x, y=y, z=0.02))
        self._trail_xy.append((x, y))
        if len(self._trail) > PATH_MAX_POINTS:
            # An odd count: every other point, both ends kept.
            self._trail, self._trail_xy = self._trail[::2], self._trail_xy[::2]
            self._trail_step *= 2.0

    def _publish_path(self, ts: Timestamp, ns: int) -> None:
        line = LinePrimitive(
            type=LinePrimitiveLineType.LineStrip,
            pose=Pose(position=_vec(0, 0, 0), orientation=IDENTITY),
            thickness=0.04, scale_invariant=False, points=list(self._trail),
            color=_color(1.0, 0.6, 0.0),
        )
        self._path.log(SceneUpdate(entities=[SceneEntity(
            timestamp=ts, frame_id=WORLD_FRAME, id="path", lines=[line])]), log_time=ns)

    def _publish_scene(self, ts: Timestamp, ns: int) -> None:
        scenario = self._scenario
        entities = [
            SceneEntity(timestamp=ts, frame_id=WORLD_FRAME, id=f"obstacle/{o.name}",
                        **obstacle_primitive(o, rgba))
            for o, rgba in zip(scenario.obstacles, scenario.obstacle_rgba, strict=True)
        ]
        goal = self._goal
        goal_pose = Pose(position=_vec(goal[0], goal[1], 0.05), orientation=IDENTITY)
        entities.append(SceneEntity(
            timestamp=ts, frame_id=WORLD_FRAME, id="goal",
            spheres=[SpherePrimitive(pose=goal_pose, size=_vec(0.3, 0.3, 0.3),
                                     color=_color(0.1, 0.9, 0.1, 0.8))],
            texts=[TextPrimitive(pose=Pose(position=_vec(goal[0], goal[1], 0.5),
                                           orientation=IDENTITY),
                                 billboard=True, font_size=14.0, scale_invariant=True,
                                 color=_color(1, 1, 1), text="goal")],
        ))
        scene, robot = SceneUpdate(entities=entities), self._robot_scene.update(ts)
        self._obstacles.log(scene, log_time=ns)
        self._robot.log(robot, log_time=ns)
        with self._lock:
            self._latched["/scene/obstacles"] = (self._obstacles, scene, ns)
            self._latched["/scene/robot"] = (self._robot, robot, ns)


def _values(instance: object) -> dict[str, object]:
    """The fields of a settings dataclass, as JSON values (inf as null)."""
    out: dict[str, object] = {}
    for f in dataclasses.fields(instance):  # type: ignore[arg-type]
        value = getattr(instance, f.name)
        if isinstance(value, float) and not math.isfinite(value):
            value = None
        if isinstance(value, bool | int | float | str) or value is None:
            out[f.name] = value
    return out


def run_settings(scenario: Scenario | RecordedScenario, controller: Controller,
                 config: RunConfig) -> dict:
    """The ``/run/settings`` message: what the run is and every setting it runs with."""
    s, goal = scenario.start, scenario.goal
    return {
        "world": scenario.name,
        "world_file": str(scenario.world_path),
        "robot_file": str(scenario.robot_path),
        "method": controller.method,
        "start": {"x": s.x, "y": s.y, "yaw": s.yaw},
        "goal": {"x": float(goal[0]), "y": float(goal[1])},
        "params": _values(controller.params),
        "heading": _values(controller.heading),
        "drive": _values(controller.drive),
        "safety": _values(controller.safety),
        "config": _values(config),
    }
