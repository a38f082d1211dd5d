"""Recording a multi-robot run to one MCAP file: a namespace of topics and frames per robot.

Robot ``r1``'s topics are ``/r1/robot/pose``, ``/r1/scan``, ``/r1/apf/state`` and
``/r1/scene/path``; its frames ``r1/base_link``, ``r1/laser`` and its links'
(``r1/left_wheel``), all on the one ``/tf`` under ``world``. Shared by all: ``/tf``,
``/scene/obstacles`` (the static obstacles and every robot's goal, labelled with its name),
``/scene/robots`` (every robot's geoms, locked to its frames) and ``/log`` (each robot's
start and end, named). A world with movers adds what a single run's recording has of them
(:mod:`~apf_mj.record.mover_scene`): ``/scene/movers``, ``/scene/mover_trails`` and a frame
``mover/<name>`` each on ``/tf``. With cameras, their images (:mod:`~apf_mj.record.camera`):
the followed robot's cameras on its topics (``/r2/camera/chase``), the world's on shared
ones (``/camera/overview``). A single-robot run's topics are left as they are
(:mod:`~apf_mj.record.topic_table`).

The file is written under ``<name>.partial`` and moved into place at the end, as a single
run's recording is (:class:`~apf_mj.record.writer.McapFile`); its metadata holds the robots
(``fleet``, with the robot the cameras follow, ``follow``) and, at the end, each robot's
outcome (``outcome/<name>``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import foxglove
import numpy as np
from foxglove.channels import (
    FrameTransformsChannel,
    LaserScanChannel,
    LogChannel,
    PoseInFrameChannel,
    SceneUpdateChannel,
)
from foxglove.messages import (
    Color,
    FrameTransform,
    FrameTransforms,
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
    Vector3,
)

from apf_mj.model.fleet import Fleet
from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Controller
from apf_mj.record.mover_scene import MoverTrails, mover_frames, movers_update
from apf_mj.record.robot_scene import RobotScene
from apf_mj.record.scenario import RecordedScenario
from apf_mj.record.scene import IDENTITY, obstacle_primitive, trail_update
from apf_mj.record.topic_table import (
    BASE_FRAME,
    PATH_PERIOD,
    SCAN_FRAME,
    SCENE_PERIOD,
    WORLD_FRAME,
    stamp,
)
from apf_mj.record.update_messages import scan_message
from apf_mj.record.writer import McapRecording, outcome_metadata
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import StepInfo
from apf_mj.sim.outcome import Outcome

ROBOT_TOPICS = {
    "robot/pose": "foxglove.PoseInFrame",
    "scan": "foxglove.LaserScan",
    "apf/state": "apf_mj.FleetState",
    "scene/path": "foxglove.SceneUpdate",
}
"""Each robot's own topics, under ``/<name>/``, and their schemas."""
SHARED_TOPICS = {
    "/tf": "foxglove.FrameTransforms",
    "/scene/obstacles": "foxglove.SceneUpdate",
    "/scene/robots": "foxglove.SceneUpdate",
    "/log": "foxglove.Log",
}
"""The topics every robot shares, and their schemas."""
STATE_SCHEMA = {
    "title": "apf_mj.FleetState",
    "description": "One robot's state at one controller update: its mode, its distance to "
                   "its goal and its clearance, in m; time in s.",
    "type": "object",
    "properties": {"time": {"type": "number"}, "mode": {"type": "string"},
                   "method": {"type": "string"}, "goal_distance": {"type": "number"},
                   "clearance": {"type": ["number", "null"]}},
}
LAYOUT_ROBOTS = tuple(f"r{k}" for k in range(1, 9))
"""The robots whose topics the shipped Foxglove layout shows: the generated scenes' names."""
TRAIL_STEP = 0.05
"""Least spacing of a trail's points [m]."""


def _json_channel(name: str, schema: dict, context: foxglove.Context) -> foxglove.Channel:
    """A JSON channel of ``schema`` (a JSON schema with a title) on topic ``name``."""
    return foxglove.Channel(name, schema=foxglove.Schema(
        name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode()),
        message_encoding="json", context=context)


def topic(name: str, which: str) -> str:
    """Robot ``name``'s topic ``which`` (a key of :data:`ROBOT_TOPICS`): ``/r1/scan``."""
    return f"/{name}/{which}"


def frame(name: str, which: str) -> str:
    """Robot ``name``'s frame ``which`` (``base_link``, ``laser``, a link): ``r1/base_link``."""
    return f"{name}/{which}"


class _RobotStream:
    """One robot's channels and trail; the observer of its updates."""

    def __init__(self, recorder: FleetRecorder, name: str, scene: RobotScene,
                 robot_origin: np.ndarray, scan_angles: tuple[float, float]) -> None:
        context = recorder.context
        self.recorder, self.name, self.scene = recorder, name, scene
        self.laser = Vector3(x=float(robot_origin[0]), y=float(robot_origin[1]),
                             z=float(robot_origin[2]) if len(robot_origin) > 2 else 0.0)
        self.angles = scan_angles
        self.pose = PoseInFrameChannel(topic(name, "robot/pose"), context=context)
        self.scan = LaserScanChannel(topic(name, "scan"), context=context)
        self.state = _json_channel(topic(name, "apf/state"), STATE_SCHEMA, context)
        self.path = SceneUpdateChannel(topic(name, "scene/path"), context=context)
        self.trail: list[Point3] = []
        self.last: tuple[float, float] | None = None
        self.path_due = 0.0
        self.method = ""
        self.body = 0

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        self.method = controller.method
        self.body = int(scenario.robot.body)
        s = scenario.start
        self.recorder.log(0.0, f"{self.name}: start ({s.x:g}, {s.y:g}, yaw {s.yaw:.3f}), "
                               f"goal ({scenario.goal[0]:g}, {scenario.goal[1]:g}), method "
                               f"{controller.method}")

    def on_step(self, info: StepInfo) -> None:
        ts, ns = stamp(info.time)
        data = info.data
        x, y, z = (float(v) for v in data.xpos[self.body])
        w, qx, qy, qz = (float(v) for v in data.xquat[self.body])
        rotation = Quaternion(x=qx, y=qy, z=qz, w=w)
        base = frame(self.name, BASE_FRAME)
        links = self.scene.transforms(data, ts)
        self.recorder.tf.log(FrameTransforms(transforms=[
            FrameTransform(timestamp=ts, parent_frame_id=WORLD_FRAME, child_frame_id=base,
                           translation=Vector3(x=x, y=y, z=z), rotation=rotation),
            FrameTransform(timestamp=ts, parent_frame_id=base,
                           child_frame_id=frame(self.name, SCAN_FRAME), translation=self.laser,
                           rotation=IDENTITY), *links]), log_time=ns)
        self.pose.log(PoseInFrame(timestamp=ts, frame_id=WORLD_FRAME, pose=Pose(
            position=Vector3(x=x, y=y, z=z), orientation=rotation)), log_time=ns)
        self.scan.log(scan_message(info.percept.ranges.tolist(), ts, self.angles,
                                   frame(self.name, SCAN_FRAME)), log_time=ns)
        clearance = info.clearance if np.isfinite(info.clearance) else None
        self.state.log({"time": info.time, "mode": info.command.mode, "method": self.method,
                        "goal_distance": info.goal_distance, "clearance": clearance},
                       log_time=ns)
        last = self.last
        if last is None or np.hypot(x - last[0], y - last[1]) >= TRAIL_STEP:
            self.last = (x, y)
            self.trail.append(Point3(x=x, y=y, z=0.02))
        if info.time >= self.path_due:
            self.path_due += PATH_PERIOD
            self.path.log(trail_update(self.trail[-1000:], ts), log_time=ns)

    def on_end(self, outcome: Outcome) -> None:
        ts, ns = stamp(outcome.sim_time)
        self.path.log(trail_update(self.trail[-1000:], ts), log_time=ns)
        self.recorder.log(outcome.sim_time, f"{self.name}: {outcome}")
        self.recorder.ended(self.name, outcome)


class FleetRecorder:
    """The recording of one multi-robot run; :attr:`observers` go to :func:`run_fleet`.

    The recorder itself observes the run as one (the shared topics, and the file's end), as a
    :class:`~apf_mj.sim.fleet.SharedObserver` tells it: once per update time, and at the end
    after the last robot's.

    Attributes:
        path: The file the recording ends up in.
        observers: One observer per robot, in the fleet's order: its own topics.
    """

    def __init__(self, path: Path | None, fleet: Fleet, overwrite: bool = False,
                 inputs: Sequence[Path] = (), label: str = "recording",
                 follow: str | None = None) -> None:
        """Open ``path`` for the run of ``fleet``; ``label`` names it in messages.

        With no ``path`` the messages are logged to :attr:`context` alone, for a live server.
        ``follow`` names the robot the recorded cameras follow, kept in the metadata.

        Raises:
            InputError: The file cannot be written (as a single run's recording).
        """
        self.path = None if path is None else Path(path)
        self.context = foxglove.Context()
        self._file: McapRecording | _NoFile = _NoFile() if self.path is None else McapRecording(
            self.path, self.context, label, overwrite, inputs)
        self.tf = FrameTransformsChannel("/tf", context=self.context)
        self._obstacles = SceneUpdateChannel("/scene/obstacles", context=self.context)
        self._robots = SceneUpdateChannel("/scene/robots", context=self.context)
        self._log = LogChannel("/log", context=self.context)
        self._fleet = fleet
        self._recorded = RecordedScenario.of(fleet.members[0].scenario)
        self._goals = [(m.name, m.scenario.goal) for m in fleet.members]
        self._streams = [
            _RobotStream(self, m.name, RobotScene.from_model(
                fleet.model, m.scenario.robot).namespaced(m.name),
                         m.scenario.robot.ray_origin,
                         (float(m.scenario.robot.ray_bearings[0]),
                          float(m.scenario.robot.ray_bearings[-1])))
            for m in fleet.members]
        self.observers = [[s] for s in self._streams]
        self._scene_due = 0.0
        movers = self._recorded.movers
        self._mover_names = [m.name for m in movers]
        self._mocap = np.array([m.mocap for m in movers], dtype=int)
        self._mover_trails = MoverTrails(self._mover_names)
        self._trail_due = 0.0
        self._mover_channels = (
            SceneUpdateChannel("/scene/movers", context=self.context),
            SceneUpdateChannel("/scene/mover_trails", context=self.context)) if movers else None
        self._file.metadata("fleet", {
            "world": fleet.name, "world_file": str(fleet.world_path),
            "robots": json.dumps([{"name": m.name, "robot_file": str(m.scenario.robot_path),
                                   "start": list(m.entry.start), "goal": list(m.entry.goal),
                                   "method": m.entry.method} for m in fleet.members]),
            **({} if follow is None else {"follow": follow})})

    @property
    def failure(self) -> str | None:
        """Why the recording could not be written to the end, one line; None if it was."""
        return self._file.failure

    def log(self, time: float, message: str) -> None:
        """A line on ``/log`` at ``time`` [s]."""
        ts, ns = stamp(time)
        self._log.log(Log(timestamp=ts, level=LogLevel.Info, message=message, name="apf_mj"),
                      log_time=ns)

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """The run starts: each robot's stream logs its own start."""

    def on_step(self, info: StepInfo) -> None:
        """Once per update time: the scene now and then, the chunk once a second."""
        if info.time >= self._scene_due:
            self._scene_due += SCENE_PERIOD
            self._publish_scene(info.time)
        if self._mover_channels is not None:
            self._publish_movers(info)
        self._file.tick(info.time)

    def _publish_movers(self, info: StepInfo) -> None:
        """The movers' frames on ``/tf``; their trails at the path's rate."""
        ts, ns = stamp(info.time)
        data = info.data
        poses = np.hstack([data.mocap_pos[self._mocap], data.mocap_quat[self._mocap]])
        values = poses.ravel().tolist()
        self.tf.log(mover_frames(self._mover_names, values, ts), log_time=ns)
        if info.time >= self._trail_due and self._mover_channels is not None:
            self._trail_due += PATH_PERIOD
            self._mover_trails.add(values)
            self._mover_channels[1].log(self._mover_trails.update(ts), log_time=ns)

    def _publish_scene(self, time: float) -> None:
        ts, ns = stamp(time)
        recorded = self._recorded
        entities = [SceneEntity(timestamp=ts, frame_id=WORLD_FRAME, id=f"obstacle/{o.name}",
                                **obstacle_primitive(o, rgba))
                    for o, rgba in zip(recorded.obstacles, recorded.obstacle_rgba, strict=True)]
        green, white = Color(r=0.1, g=0.9, b=0.1, a=0.8), Color(r=1.0, g=1.0, b=1.0, a=1.0)
        for name, goal in self._goals:
            gx, gy = float(goal[0]), float(goal[1])
            entities.append(SceneEntity(
                timestamp=ts, frame_id=WORLD_FRAME, id=f"goal/{name}",
                spheres=[SpherePrimitive(pose=Pose(position=Vector3(x=gx, y=gy, z=0.05),
                                                   orientation=IDENTITY),
                                         size=Vector3(x=0.3, y=0.3, z=0.3), color=green)],
                texts=[TextPrimitive(pose=Pose(position=Vector3(x=gx, y=gy, z=0.5),
                                               orientation=IDENTITY),
                                     billboard=True, font_size=14.0, scale_invariant=True,
                                     color=white, text=f"goal {name}")]))
        self._obstacles.log(SceneUpdate(entities=entities), log_time=ns)
        for stream in self._streams:  # each robot's own update: entity ids stay apart
            self._robots.log(stream.scene.update(ts), log_time=ns)
        if self._mover_channels is not None:
            self._mover_channels[0].log(movers_update(recorded.movers, recorded.mover_geoms, ts),
                                        log_time=ns)

    def ended(self, name: str, outcome: Outcome) -> None:
        """Robot ``name`` ended with ``outcome``: its outcome into the metadata."""
        self._file.metadata(f"outcome/{name}", outcome_metadata(outcome))

    def on_end(self, outcome: Outcome) -> None:
        """After the last robot's end: the file is finished."""
        self.close()

    def close(self) -> None:
        """Finish the file and move it into place; safe to call twice."""
        self._file.close()

    def discard(self) -> None:
        """Remove the partial file of a run that stopped on an error; a finished one stays."""
        self._file.discard()


class _NoFile:
    """What a :class:`FleetRecorder` with no file writes to: nothing."""

    failure: str | None = None

    def metadata(self, name: str, values: dict[str, str]) -> None:
        """Nothing to keep them in."""

    def tick(self, time: float) -> None:
        """Nothing to flush."""

    def close(self) -> None:
        """Nothing to finish."""

    def discard(self) -> None:
        """Nothing to remove."""
