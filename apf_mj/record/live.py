"""Watching a run live in Foxglove over its WebSocket protocol, paced to real time.

The server speaks the ``foxglove.sdk.v1`` WebSocket subprotocol (the Foxglove app's; a client
that offers only the older ``foxglove.websocket.v1`` is refused). It advertises the ``time``
capability and broadcasts simulated time at every update, so Foxglove's clock follows the run.
A viewer that subscribes after the start is sent the run's latched messages again (the start
line on ``/log``, ``/run/settings``, the scenes): see :meth:`Publisher.republish`.

Given the run's end (its time limit), the server also advertises playback control, with the run
from 0 to its end as the playback range: Foxglove's playback bar then pauses and resumes the run
and changes its speed (a live run cannot seek; a seek is ignored).

The run's settings (the field's, the heading control's and the safety layer's) appear in
Foxglove's Parameters panel, and a value set there takes effect at the next controller update.
It is checked as ``--set`` checks it: a bad value is refused with a status message and the run
goes on as it was. Every change, taken or refused, is a line on ``/log`` (and so in the
recording).

The server also takes client publishing (JSON): a point published on ``/clicked_point``
(``geometry_msgs/PointStamped``, the 3D panel's "Publish point" tool) or a pose on
``/move_base_simple/goal`` or ``/goal_pose`` (``geometry_msgs/PoseStamped``, "Publish pose")
in the ``world`` frame becomes the run's new goal at the next update; the goal marker moves
there.
"""

from __future__ import annotations

import json
import math
import threading
import time as wallclock
from collections.abc import Callable
from typing import TYPE_CHECKING

import foxglove
import numpy as np
from foxglove.websocket import (
    Capability,
    ChannelView,
    Client,
    ClientChannel,
    Parameter,
    PlaybackCommand,
    PlaybackControlRequest,
    PlaybackState,
    PlaybackStatus,
    ServerListener,
    StatusLevel,
)

from apf_mj.errors import InputError, ParameterError, PlacementError
from apf_mj.model.world import Scenario, check_goal
from apf_mj.nav.controller import Controller
from apf_mj.sim.config import RunConfig
from apf_mj.sim.inbox import Inbox
from apf_mj.sim.loop import StepInfo
from apf_mj.sim.outcome import Outcome

if TYPE_CHECKING:
    from foxglove.messages import LogLevel

    from apf_mj.record.publisher import Publisher


ECHO_LIMIT = 300
"""The most characters of a refused request that a status message and ``/log`` repeat."""


def bounded(message: str, limit: int = ECHO_LIMIT) -> str:
    """``message``, cut to ``limit`` characters with a note of how many were left out."""
    if len(message) <= limit:
        return message
    return f"{message[:limit]}... ({len(message) - limit:,} more characters left out)"


class _Listener(ServerListener):
    """Sends a late subscriber the latched messages; hands playback requests to the server."""

    def __init__(self, publisher: Publisher | None, server: LiveServer) -> None:
        self._publisher = publisher
        self._server = server
        self._topics: dict[tuple[int, int], str] = {}  # (client, channel) -> topic
        self._subscribed: set[tuple[int, int]] = set()  # (client, channel)

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        from apf_mj.record.topic_table import LATCHED_TOPICS

        self._subscribed.add((client.id, channel.id))
        if self._publisher is not None and channel.topic in LATCHED_TOPICS:
            self._publisher.republish(channel.topic)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        # Also called for each subscription of a viewer that disconnects.
        self._subscribed.discard((client.id, channel.id))
        if not self._subscribed:
            self._server.viewers_gone()

    def on_playback_control_request(
        self, playback_control_request: PlaybackControlRequest
    ) -> PlaybackState | None:
        return self._server.control(playback_control_request)

    def on_get_parameters(self, client: Client, param_names: list[str],
                          request_id: str | None = None) -> list[Parameter]:
        return self._server.parameters(param_names)

    def on_set_parameters(self, client: Client, parameters: list[Parameter],
                          request_id: str | None = None) -> list[Parameter]:
        return self._server.set_parameters(parameters)

    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        self._topics[(client.id, channel.id)] = channel.topic

    def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
        self._topics.pop((client.id, client_channel_id), None)

    def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
        topic = self._topics.get((client.id, client_channel_id))
        if topic is not None:
            self._server.client_message(topic, data)


MIN_SPEED, MAX_SPEED = 0.01, 1000.0
"""Pacing speeds allowed: slower than 1/100 of real time would look frozen."""
NAP = 0.05
"""Longest sleep while pacing, between looks at whether the run should stop [s]."""
GOAL_TOPICS = ("/clicked_point", "/move_base_simple/goal", "/goal_pose")
"""Topics a viewer may publish a new goal on (a point or a pose, JSON)."""


def check_speed(speed: float) -> None:
    """Refuse a pacing speed outside :data:`MIN_SPEED` to :data:`MAX_SPEED` (0: unpaced).

    Raises:
        InputError: It is.
    """
    if not (speed == 0 or MIN_SPEED <= speed <= MAX_SPEED):
        raise InputError(f"live speed must be 0 (unpaced) or from {MIN_SPEED:g} to "
                         f"{MAX_SPEED:g}, got {speed:g}")


class LiveServer:
    """A run observer that serves a Foxglove context live and paces the run.

    Attributes:
        speed: Simulated seconds per wall-clock second; 0 runs as fast as it can.
        stop_when: Asked while pacing; a true answer (a signal's name) ends the wait.
        paused: Whether a viewer has paused the run.
    """

    def __init__(self, context: foxglove.Context, host: str = "127.0.0.1", port: int = 8765,
                 speed: float = 1.0, publisher: Publisher | None = None,
                 end: float | None = None, steering: str | None = None) -> None:
        """Start the server now, so a busy port fails before the run.

        Args:
            context: The run's Foxglove context.
            host: Address to listen on.
            port: Port to listen on; 0 picks a free one.
            speed: Pace of the run.
            publisher: The run's publisher on ``context``: it sends late subscribers the latched
                messages again; without it they wait for the next periodic ones.
            end: The run's time limit [s]; with it, Foxglove's playback bar controls the run.
            steering: Why the run takes no settings or goal from the viewers (a world of
                several robots); None where it does.

        Raises:
            InputError: The server cannot listen on ``host:port``.
        """
        check_speed(speed)
        self.speed = speed
        self.stop_when: Callable[[], object] | None = None
        self.paused = False
        self._end = end
        self._period = 0.0
        self._stopped = False
        self._lock = threading.Lock()
        self._time = 0.0
        self._publisher = publisher
        self._steering = steering
        self._settings: dict[str, float] = {}
        self._controller: Controller | None = None
        self._scenario: Scenario | None = None
        self.inbox = Inbox()
        """Settings and goals from the viewers, for the loop to take at the next update."""
        span = None if end is None else (0, round(end * 1e9))
        try:
            self._server = foxglove.start_server(
                name="apf-mj", host=host, port=port, context=context,
                capabilities=[Capability.Time, Capability.Parameters,
                              Capability.ClientPublish],
                supported_encodings=["json"],
                playback_time_range=span,
                server_listener=_Listener(publisher, self))
        except Exception as exc:  # foxglove reports bind failures as RuntimeError
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise InputError(f"live server {host}:{port}: cannot listen ({reason})") from None
        self.port = self._server.port
        self._started = 0.0

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """Start the real-time clock and Foxglove's at zero; show the run's settings."""
        from apf_mj.record.topic_table import run_settings

        settings = run_settings(scenario, controller, config)
        values = {name: float(value) for group in ("params", "heading", "safety")
                  for name, value in settings[group].items()
                  if isinstance(value, int | float) and not isinstance(value, bool)}
        with self._lock:
            self._started = wallclock.perf_counter()
            self._time = 0.0
            self._period = config.control_period
            self._settings = values
            self._controller = controller
            self._scenario = scenario
        self._server.broadcast_time(0)
        self._server.publish_parameter_values(self.parameters([]))

    def _stopping(self) -> bool:
        return self.stop_when is not None and bool(self.stop_when())

    def on_step(self, info: StepInfo) -> None:
        """Wait while paused and until the wall clock has caught up, then broadcast the time."""
        with self._lock:
            self._time = info.time
        while self.paused and not self._stopping():
            wallclock.sleep(NAP)
        if self.speed > 0:
            # In short naps, so a stop (SIGINT, SIGTERM) or a pause is seen at once.
            while not self._stopping():
                with self._lock:
                    ahead = info.time / self.speed - (wallclock.perf_counter() - self._started)
                if ahead <= 0 or self.paused:
                    break
                wallclock.sleep(min(ahead, NAP))
            while self.paused and not self._stopping():
                wallclock.sleep(NAP)
        self._server.broadcast_time(round(info.time * 1e9))

    def control(self, request: PlaybackControlRequest) -> PlaybackState:
        """Pause, resume or change the speed of the run, as Foxglove's playback bar asks.

        Called on the server's thread. The pacing clock is set anew so that simulated time goes
        on from where it is at the new speed; a seek is ignored. A pause at the end of the
        playback range (Foxglove's player pauses there) or once the run has ended is not
        taken: it would hold the run at its last update for ever.
        """
        with self._lock:
            speed = request.playback_speed
            if speed > 0:
                self.speed = min(max(speed, MIN_SPEED), MAX_SPEED)
            at_end = self._stopped or (self._end is not None
                                       and self._time + self._period >= self._end - 1e-9)
            self.paused = request.playback_command == PlaybackCommand.Pause and not at_end
            if self.speed > 0:
                self._started = wallclock.perf_counter() - self._time / self.speed
            return self._state(request.request_id)

    def viewers_gone(self) -> None:
        """No viewer is subscribed any more: a run one of them paused goes on.

        Called on the server's thread. Nobody is left to resume it: it stayed paused for ever.
        """
        from foxglove.messages import LogLevel

        with self._lock:
            was = self.paused
            self.paused = False
        if was and not self._stopped:
            self._log(LogLevel.Info, f"playback: every viewer left the paused run at "
                                     f"t={self._now():.3f} s; it goes on")

    def parameters(self, names: list[str]) -> list[Parameter]:
        """The run's settings of ``names`` (every one if empty) as Foxglove parameters."""
        with self._lock:
            values = dict(self._settings)
        wanted = names or list(values)
        return [Parameter(name, value=values[name]) for name in wanted if name in values]

    def set_parameters(self, parameters: list[Parameter]) -> list[Parameter]:
        """Take new settings from the Parameters panel for the next update, or refuse them.

        Called on the server's thread. The values are checked against the controller's
        settings as ``--set`` checks them; the taken ones go to :attr:`inbox`. Either way a
        line goes to ``/log`` and, if refused, a warning to the viewer's status bar.

        Returns:
            Every setting as it will be, so that the Parameters panel shows the values in force.
        """
        from foxglove.messages import LogLevel

        asked = {p.name: p.get_value() for p in parameters}
        text = ", ".join(f"{name}={value!r}" for name, value in asked.items())
        controller = self._controller
        try:
            if self._steering is not None:
                raise ParameterError(self._steering)
            if controller is None:
                raise ParameterError("the run has not started")
            if any(isinstance(v, bool) or not isinstance(v, int | float | str)
                   for v in asked.values()):
                raise ParameterError("values must be numbers")
            controller.tuned(asked)  # type: ignore[arg-type]  # checked just above
        except ParameterError as exc:
            self._refuse(f"parameters: {text} refused from Foxglove: {exc}", "apf-mj-parameters")
            return self.parameters([])
        values = {name: float(value) for name, value in asked.items()}  # type: ignore[arg-type]
        self.inbox.post_settings(values)
        with self._lock:
            self._settings.update(values)
        self._log(LogLevel.Info, f"parameters: {text} set from Foxglove at t={self._now():.3f} s, "
                                 "in force from the next update")
        current = self.parameters([])
        self._server.publish_parameter_values(current)
        return current

    def client_message(self, topic: str, data: bytes) -> None:
        """A message a viewer published: on a goal topic, the run's new goal.

        Called on the server's thread. A message that is not a point or pose in the ``world``
        frame is refused with a warning on the status bar and ``/log``.
        """
        from foxglove.messages import LogLevel

        if topic not in GOAL_TOPICS:
            return
        if self._steering is not None:
            self._refuse(f"goal on {topic} refused: {self._steering}", "apf-mj-goal")
            return
        try:
            goal = goal_of(data)
            with self._lock:
                scenario = self._scenario
            if scenario is not None:  # as a world's goal: on the floor, outside the obstacles
                goal = check_goal(scenario, goal)
        except (ValueError, PlacementError) as exc:
            self._refuse(f"goal on {topic} refused: {exc}", "apf-mj-goal")
            return
        self.inbox.post_goal(goal)  # the goal marker moves when the run heads there
        self._log(LogLevel.Info, f"goal: ({goal[0]:.3f}, {goal[1]:.3f}) set from Foxglove on "
                                 f"{topic} at t={self._now():.3f} s, headed for from the next "
                                 "update")

    def _now(self) -> float:
        """The simulated time of the latest update [s]."""
        with self._lock:
            return self._time

    def _refuse(self, message: str, status_id: str) -> None:
        """A viewer's request refused: a warning on its status bar and on ``/log``.

        At most :data:`ECHO_LIMIT` characters of it: a viewer may send a parameter named with a
        megabyte, or a list of a hundred thousand values, and every viewer sees the status.
        """
        from foxglove.messages import LogLevel

        message = bounded(message)
        self._server.publish_status(message, StatusLevel.Warning, status_id)
        self._log(LogLevel.Warning, message)

    def _log(self, level: LogLevel, message: str) -> None:
        if self._publisher is not None:
            self._publisher.log(self._now(), level, message)

    def _state(self, request_id: str | None, ended: bool = False) -> PlaybackState:
        status = PlaybackStatus.Ended if ended else (
            PlaybackStatus.Paused if self.paused else PlaybackStatus.Playing)
        return PlaybackState(status=status, current_time=round(self._time * 1e9),
                             playback_speed=self.speed or 1.0, did_seek=False,
                             request_id=request_id)

    def on_end(self, outcome: Outcome) -> None:
        """Tell the viewers the run has ended and stop serving.

        The server is never called with the lock held: a viewer's request, on the server's
        thread, waits for the lock while the server may wait for that thread.
        """
        with self._lock:
            self.paused = False
            self._stopped = True
            state = self._state(None, ended=True)
        self._server.broadcast_playback_state(state)
        self._server.stop()


def goal_of(data: bytes) -> np.ndarray:
    """The goal (x, y) [m] in a viewer's JSON ``PointStamped`` or ``PoseStamped``.

    Raises:
        ValueError: Not JSON, not a point or pose, not finite, or in a frame other than
            ``world``.
    """
    from apf_mj.record.topic_table import WORLD_FRAME

    try:
        message = json.loads(data)
    except (ValueError, RecursionError):  # not UTF-8 or JSON, 5000 digits, nested too deeply
        raise ValueError("not a JSON message") from None
    if not isinstance(message, dict):
        raise ValueError("not a point or a pose")
    frame = (message.get("header") or {}).get("frame_id", WORLD_FRAME) \
        if isinstance(message.get("header", {}), dict) else None
    if frame not in (WORLD_FRAME, "", None):
        raise ValueError(f"frame {frame!r} is not the {WORLD_FRAME!r} frame")
    point = message.get("point")
    if point is None and isinstance(message.get("pose"), dict):
        point = message["pose"].get("position")
    try:
        x, y = float(point["x"]), float(point["y"])  # type: ignore[index]
    except (TypeError, KeyError, ValueError):
        raise ValueError("no point.x/y or pose.position.x/y") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"goal ({x}, {y}) is not finite")
    return np.array([x, y])
