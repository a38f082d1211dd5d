"""Watching a run live in Foxglove over its WebSocket protocol, paced to real time."""

from __future__ import annotations

import time as wallclock

import foxglove

from apf_mj.errors import InputError
from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Controller
from apf_mj.sim.loop import Outcome, RunConfig, StepInfo


class LiveServer:
    """A run observer that serves a Foxglove context live and paces the run.

    Attributes:
        speed: Simulated seconds per wall-clock second; 0 runs as fast as it can.
    """

    def __init__(self, context: foxglove.Context, host: str = "127.0.0.1", port: int = 8765,
                 speed: float = 1.0) -> None:
        """Start the server now, so a busy port fails before the run.

        Raises:
            InputError: The server cannot listen on ``host:port``.
        """
        if speed < 0:
            raise InputError(f"live speed must be >= 0, got {speed:g}")
        self.speed = speed
        try:
            self._server = foxglove.start_server(name="apf-mj", host=host, port=port,
                                                 context=context)
        except Exception as exc:  # foxglove reports bind failures as RuntimeError
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise InputError(f"live server {host}:{port}: cannot listen ({reason})") from None
        self.port = self._server.port
        self._started = 0.0

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """Start the real-time clock."""
        self._started = wallclock.perf_counter()

    def on_step(self, info: StepInfo) -> None:
        """Wait until the wall clock has caught up with simulated time."""
        if self.speed > 0:
            ahead = info.time / self.speed - (wallclock.perf_counter() - self._started)
            if ahead > 0:
                wallclock.sleep(ahead)

    def on_end(self, outcome: Outcome) -> None:
        """Stop serving."""
        self._server.stop()
