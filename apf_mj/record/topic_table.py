"""The topics a run publishes for Foxglove: their names, frames, rates and schemas.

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

The start line, the settings and the two scenes are *latched* (:data:`LATCHED_TOPICS`): the
publisher (:meth:`~apf_mj.record.publisher.Publisher.republish`) sends the latest of one again,
at its own time, for a live viewer that subscribes after the start.

The three JSON schemas are apf_mj's own; beside each is the function that writes its messages.
Timestamps and log times are simulation time (:func:`stamp`), so the same run gives the same
messages.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import orjson
from foxglove.messages import Timestamp

if TYPE_CHECKING:
    from apf_mj.model.world import Scenario
    from apf_mj.nav.controller import Controller
    from apf_mj.record.scenario import RecordedScenario
    from apf_mj.sim.config import RunConfig

WORLD_FRAME = "world"
BASE_FRAME = "base_link"
SCAN_FRAME = "laser"

SCENE_PERIOD = 1.0
"""Sim time between republications of the static scene [s]."""
PATH_PERIOD = 0.2
"""Sim time between updates of the trail [s]."""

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
LATCHED_TOPICS = ("/log", "/run/settings", "/scene/obstacles", "/scene/robot", "/scene/movers")
"""Topics whose latest message a late live viewer is sent again (for ``/log``, the start);
``/scene/movers`` only in a world with movers (:mod:`~apf_mj.record.mover_scene`)."""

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
