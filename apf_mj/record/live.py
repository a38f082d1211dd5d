"""Watching a run live in Foxglove over its WebSocket protocol, paced to real time.

The server speaks the ``foxglove.sdk.v1`` WebSocket subprotocol (the Foxglove app's; a client
that offers only the older ``foxglove.websocket.v1`` is refused). It advertises the ``time``
capability and broadcasts simulated time at every update, so Foxglove's clock follows the run.
A viewer that subscribes after the start is sent the run's latched messages again (the start
line on ``/log``, ``/run/settings``, the scenes): see :meth:`Publisher.republish`.
"""

from __future__ import annotations

import time as wallclock
from collections.abc import Callable
from typing import TYPE_CHECKING

import foxglove
from foxglove.websocket import Capability, ChannelView, Client, ServerListener

from apf_mj.errors import InputError
from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Controller
from apf_mj.sim.loop import Outcome, RunConfig, StepInfo

if TYPE_CHECKING:
    from apf_mj.record.topics import Publisher


class _LateViewers(ServerListener):
    """Sends a subscriber the latched message of the topic it subscribes to."""

    def __init__(self, publisher: Publisher) -> None:
        self._publisher = publisher

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        from apf_mj.record.topics import LATCHED_TOPICS

        if channel.topic in LATCHED_TOPICS:
            self._publisher.republish(channel.topic)


MIN_SPEED, MAX_SPEED = 0.01, 1000.0
"""Pacing speeds allowed: slower than 1/100 of real time would look frozen."""
NAP = 0.05
"""Longest sleep while pacing, between looks at whether the run should stop [s]."""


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
    """

    def __init__(self, context: foxglove.Context, host: str = "127.0.0.1", port: int = 8765,
                 speed: float = 1.0, publisher: Publisher | None = None) -> None:
        """Start the server now, so a busy port fails before the run.

        ``publisher``, the run's publisher on ``context``, sends late subscribers the latched
        messages again; without it they wait for the next periodic ones.

        Raises:
            InputError: The server cannot listen on ``host:port``.
        """
        check_speed(speed)
        self.speed = speed
        self.stop_when: Callable[[], object] | None = None
        try:
            self._server = foxglove.start_server(
                name="apf-mj", host=host, port=port, context=context,
                capabilities=[Capability.Time],
                server_listener=_LateViewers(publisher) if publisher is not None else None)
        except Exception as exc:  # foxglove reports bind failures as RuntimeError
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise InputError(f"live server {host}:{port}: cannot listen ({reason})") from None
        self.port = self._server.port
        self._started = 0.0

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """Start the real-time clock and Foxglove's at zero."""
        self._started = wallclock.perf_counter()
        self._server.broadcast_time(0)

    def on_step(self, info: StepInfo) -> None:
        """Wait until the wall clock has caught up with simulated time, then broadcast it."""
        if self.speed > 0:
            ahead = info.time / self.speed - (wallclock.perf_counter() - self._started)
            # In short naps, so a stop (SIGINT, SIGTERM) is seen at once.
            while ahead > 0 and not (self.stop_when is not None and self.stop_when()):
                wallclock.sleep(min(ahead, NAP))
                ahead = info.time / self.speed - (wallclock.perf_counter() - self._started)
        self._server.broadcast_time(round(info.time * 1e9))

    def on_end(self, outcome: Outcome) -> None:
        """Stop serving."""
        self._server.stop()
