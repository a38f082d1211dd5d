"""Publishing a run to the channels of a Foxglove context, update by update.

:class:`Publisher` is a run observer. It logs every controller update to the channels of a
``foxglove.Context``; whatever sinks are attached to that context (an MCAP file, a live WebSocket
server) receive the messages. Timestamps and log times are simulation time, so the same run gives
the same messages. What it publishes, on which topic and how often, is
:mod:`~apf_mj.record.topic_table`'s table.

An update reaches it as a row of numbers (:mod:`~apf_mj.record.row`), captured from its
:class:`~apf_mj.sim.loop.StepInfo` here or in the run's process (a recording process of its
own, :mod:`~apf_mj.record.background`); :meth:`Publisher.publish` builds the messages from the
row. The frames, the pose, the scan, the force arrows and the obstacles' scene are encoded by
the :class:`~apf_mj.record.update_messages.UpdateEncoders` seam, the other scenes and the log
by the SDK's channels, the JSON topics by orjson.

The start line, the settings and the two scenes are *latched*: :meth:`Publisher.republish` sends
the latest of one again, at its own time, for a live viewer that subscribes after the start.
"""

from __future__ import annotations

import json
import math
import threading
from collections.abc import Sequence
from typing import Any, Protocol

import foxglove
import numpy as np
from foxglove.channels import (
    LogChannel,
    SceneUpdateChannel,
)
from foxglove.messages import (
    FrameTransforms,
    LaserScan,
    Log,
    LogLevel,
    Point3,
    PoseInFrame,
    SceneUpdate,
    Timestamp,
)

from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Controller
from apf_mj.nav.drive import WheelSpeeds
from apf_mj.record.estimate_scene import SLOTS, estimates_update, sight_of
from apf_mj.record.mover_scene import MoverTrails, mover_frames, movers_update
from apf_mj.record.row import (
    ATTRACTIVE,
    BASE_POSITION,
    BASE_QUAT,
    CLEARANCE,
    GOAL,
    GOAL_DISTANCE,
    MEASURED,
    OBSTACLES,
    POSITION,
    REPULSIVE,
    TIME,
    TWIST,
    WHEELS,
    Capture,
    UpdateLayout,
)
from apf_mj.record.scenario import RecordedScenario
from apf_mj.record.scene import arrow_numbers, trail_update
from apf_mj.record.templates import EncoderType, MessageTemplate
from apf_mj.record.topic_table import (
    PATH_PERIOD,
    SCENE_PERIOD,
    SETTINGS_SCHEMA,
    STATE_SCHEMA,
    WHEELS_SCHEMA,
    run_settings,
    stamp,
    state_json,
    wheels_json,
)
from apf_mj.record.update_messages import UpdateEncoders
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import StepInfo
from apf_mj.sim.outcome import Outcome
from apf_mj.sim.sensing import ranges_of

PATH_STEP = 0.02
"""Distance the robot moves before the trail gets a new point, at first [m]."""
PATH_MAX_POINTS = 1000
"""Most points the trail keeps. Past it, every other point goes and the step doubles, so a run
of any length costs the same memory and the same bytes per trail update."""


class _Channel(Protocol):
    """A channel, typed or JSON, that a latched message is logged on again."""

    def log(self, message: Any, /, *, log_time: int | None = None) -> None: ...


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


class Publisher:
    """Publishes a run's streams to the channels of a Foxglove context."""

    def __init__(self, context: foxglove.Context, encoder: EncoderType = MessageTemplate
                 ) -> None:
        """Create the channels in ``context``; sinks attached to it receive the messages.

        Args:
            context: The Foxglove context to log to.
            encoder: How the frames, the pose and the forces are encoded
                (:class:`~apf_mj.record.update_messages.UpdateEncoders`): by templates of the
                SDK's encoding, or :class:`~apf_mj.record.templates.SdkEncoder`.
        """
        self.context = context  # the channels close when their context is dropped
        self._encoder = encoder
        # The frames, the pose, the scan, the forces and the obstacles go out as bytes (the
        # SDK's encoding, made by their encoders); the channels are those of their SDK types,
        # schema and all.
        self._tf = _protobuf_channel("/tf", FrameTransforms, context)
        self._pose = _protobuf_channel("/robot/pose", PoseInFrame, context)
        self._scan = _protobuf_channel("/scan", LaserScan, context)
        self._obstacles = _protobuf_channel("/scene/obstacles", SceneUpdate, context)
        self._robot = SceneUpdateChannel("/scene/robot", context=context)
        self._path = SceneUpdateChannel("/scene/path", context=context)
        self._forces = _protobuf_channel("/apf/forces", SceneUpdate, context)
        self._state = _json_channel("/apf/state", STATE_SCHEMA, context)
        self._wheels = _json_channel("/wheels", WHEELS_SCHEMA, context)
        self._log = LogChannel("/log", context=context)
        self._settings = _json_channel("/run/settings", SETTINGS_SCHEMA, context)
        self._lock = threading.Lock()
        self._latched: dict[str, tuple[_Channel, Any, int]] = {}
        # A world with movers adds their channels at its start (mover_scene.MOVER_TOPICS).
        self._mover_channels: tuple[SceneUpdateChannel, SceneUpdateChannel] | None = None
        self._mover_trails: MoverTrails | None = None
        # A tracking controller adds the channel of its estimates (estimate_scene).
        self._estimates: SceneUpdateChannel | None = None

    # --- observer ---------------------------------------------------------------------

    def on_start(self, scenario: Scenario | RecordedScenario, controller: Controller,
                 config: RunConfig) -> None:
        """Remember the scene and announce the run."""
        if isinstance(scenario, Scenario):
            scenario = RecordedScenario.of(scenario)
        self._scenario = scenario
        self._goal_values = np.asarray(scenario.goal, dtype=float).tolist()
        self._cutoffs = np.asarray(scenario.robot.ray_cutoff, dtype=float)
        self._controller = controller
        robot = scenario.robot
        self._force_scale = controller.params.k * controller.params.d
        self._robot_scene = scenario.robot_scene
        movers = scenario.movers
        sight = sight_of(controller)
        self.layout = UpdateLayout(len(self._robot_scene.bodies), len(robot.ray_adr),
                                   len(movers), SLOTS if sight is not None else 0)
        self._capture = Capture(robot, self._robot_scene.bodies, self.layout,
                                mocap=np.array([m.mocap for m in movers], dtype=int),
                                sight=sight)
        if sight is not None and self._estimates is None:
            self._estimates = SceneUpdateChannel("/apf/movers", context=self.context)
        self._mover_names = [m.name for m in movers]
        self._mover_trails = MoverTrails(self._mover_names) if movers else None
        if movers and self._mover_channels is None:
            self._mover_channels = (
                SceneUpdateChannel("/scene/movers", context=self.context),
                SceneUpdateChannel("/scene/mover_trails", context=self.context))
        self._encoders = UpdateEncoders.of(scenario, self._encoder)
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
        """The scans of :class:`~apf_mj.record.row.Capture` rows, (n, layout size) [m].

        A beam that hit nothing is +inf.
        """
        return ranges_of(rows[:, self.layout.raw_ranges], self._cutoffs).tolist()

    def publish(self, values: list[float], mode: str, ranges: list[float]) -> None:
        """Publish one update from its :class:`~apf_mj.record.row.Capture` row, mode and scan.

        ``values`` is the row as plain floats (``row.tolist()``), cheaper to read one by one
        than NumPy's; ``ranges`` its scan (:meth:`ranges_of`, made for many rows at once).
        """
        time = values[TIME]
        ts, ns = stamp(time)
        self._last_time = time
        x, y, z = values[BASE_POSITION]
        w, qx, qy, qz = values[BASE_QUAT]
        pose = [x, y, z, qx, qy, qz, w]
        self._publish_tf(values, pose, ts, ns)
        trails = self._mover_trails
        if trails is not None:
            poses = values[self.layout.mover_poses]
            self._tf.log(mover_frames(self._mover_names, poses, ts).encode(), log_time=ns)
            if time >= self._path_due:
                trails.add(poses)
        self._publish_pose(pose, ts, ns)
        self._publish_scan(ranges, ts, ns)
        self._publish_forces(values, ts, ns)
        if self._estimates is not None and self.layout.estimates:
            self._estimates.log(estimates_update(values[self.layout.mover_estimates],
                                                 values[BASE_POSITION] + values[BASE_QUAT], ts),
                                log_time=ns)
        self._publish_json(values, mode, ns)
        self._extend_trail(values[POSITION])
        goal = values[GOAL]
        moved = goal != self._goal_values
        if moved:
            self._goal_values = goal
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
        self._tf.log(self._encoders.frames.encode(pose + links, ts), log_time=ns)

    def _publish_pose(self, pose: list[float], ts: Timestamp, ns: int) -> None:
        self._pose.log(self._encoders.pose.encode(pose, ts), log_time=ns)

    def _publish_scan(self, ranges: list[float], ts: Timestamp, ns: int) -> None:
        self._scan.log(self._encoders.scan.encode(ranges, ts), log_time=ns)

    def _publish_forces(self, values: list[float], ts: Timestamp, ns: int) -> None:
        (ax, ay), (rx, ry) = values[ATTRACTIVE], values[REPULSIVE]
        scale = self._force_scale
        numbers = [*values[POSITION], *arrow_numbers(ax, ay, scale),
                   *arrow_numbers(rx, ry, scale), *arrow_numbers(ax + rx, ay + ry, scale)]
        self._forces.log(self._encoders.forces.encode(numbers, ts), log_time=ns)

    def _publish_json(self, values: list[float], mode: str, ns: int) -> None:
        # orjson: the same numbers as json.dumps gives (the shortest text that reads back
        # exactly), non-finite ones as null, at a fifth of the cost.
        time = values[TIME]
        measured = values[MEASURED]
        self._state.log(state_json(time, mode, self._controller.method, values[ATTRACTIVE],
                                   values[REPULSIVE], values[GOAL_DISTANCE],
                                   values[CLEARANCE], int(values[OBSTACLES])), log_time=ns)
        twist = self._scenario.robot.drive.twist(WheelSpeeds(*measured))
        self._wheels.log(wheels_json(time, values[WHEELS], measured, values[TWIST],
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
        self._path.log(trail_update(self._trail, ts), log_time=ns)
        if self._mover_trails is not None and self._mover_channels is not None:
            self._mover_channels[1].log(self._mover_trails.update(ts), log_time=ns)

    def _publish_scene(self, ts: Timestamp, ns: int) -> None:
        scene = self._encoders.obstacles.encode(self._goal_values, ts)
        robot = self._robot_scene.update(ts)
        self._obstacles.log(scene, log_time=ns)
        self._robot.log(robot, log_time=ns)
        with self._lock:
            self._latched["/scene/obstacles"] = (self._obstacles, scene, ns)
            self._latched["/scene/robot"] = (self._robot, robot, ns)
        if self._mover_trails is not None and self._mover_channels is not None:
            movers = movers_update(self._scenario.movers, self._scenario.mover_geoms, ts)
            self._mover_channels[0].log(movers, log_time=ns)
            with self._lock:
                self._latched["/scene/movers"] = (self._mover_channels[0], movers, ns)

