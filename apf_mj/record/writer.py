"""Recording a run to an MCAP file with foxglove-sdk (protobuf messages, zstd chunks).

:class:`McapRecording` opens the file when it is made, so a bad output path fails before the run
starts. It closes the current chunk every second of simulated time, so a killed process loses at
most that much; a Ctrl-C or SIGTERM ends the run normally and the file gets its summary and index.
MCAP metadata holds the scenario (``scenario``) and, once the run ends, its outcome (``outcome``).
"""

from __future__ import annotations

import datetime as dt
import json
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import foxglove
import mujoco
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from apf_mj._version import __version__
from apf_mj.errors import InputError
from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Controller
from apf_mj.sim.loop import Outcome, RunConfig, StepInfo

FLUSH_PERIOD = 1.0
"""Sim time between chunk flushes: the most a killed run loses [s]."""
PROFILE = "apf_mj"


def default_path(folder: Path, world: str, method: str, now: dt.datetime | None = None) -> Path:
    """``folder/<UTC time>_<world>_<method>.mcap``, suffixed ``-2``, ``-3``... if taken."""
    now = now or dt.datetime.now(dt.UTC)
    stem = f"{now:%Y%m%dT%H%M%SZ}_{world}_{method}"
    path = folder / f"{stem}.mcap"
    n = 2
    while path.exists():
        path = folder / f"{stem}-{n}.mcap"
        n += 1
    return path


def _package_version(name: str) -> str:
    try:
        return version(name)
    except PackageNotFoundError:
        return "unknown"


def scenario_metadata(scenario: Scenario, controller: Controller, config: RunConfig) -> dict:
    """The scenario as MCAP metadata: string keys and values."""
    params = {f: getattr(controller.params, f) for f in type(controller.params).names()}
    s = scenario.start
    return {
        "world": scenario.name,
        "world_file": str(scenario.world_path),
        "robot_file": str(scenario.robot_path),
        "method": controller.method,
        "perception": config.perception,
        "params": json.dumps(params),
        "start": json.dumps([s.x, s.y, s.yaw]),
        "goal": json.dumps(scenario.goal.tolist()),
        "control_period": repr(config.control_period),
        "time_limit": repr(config.time_limit),
        "goal_tolerance": repr(config.goal_tolerance),
        "apf_mj_version": __version__,
        "mujoco_version": mujoco.__version__,
        "foxglove_sdk_version": _package_version("foxglove-sdk"),
    }


def outcome_metadata(outcome: Outcome) -> dict[str, str]:
    """The outcome as MCAP metadata: every field as JSON text."""
    return {key: json.dumps(value) for key, value in outcome.to_dict().items()}


class McapRecording:
    """A run observer that owns the MCAP file of a Foxglove context.

    Attributes:
        path: The file being written.
    """

    def __init__(self, path: Path, context: foxglove.Context, option: str = "--out") -> None:
        """Open ``path`` for writing the messages logged to ``context``.

        Raises:
            InputError: The folder is missing or not writable, or the path is a folder.
        """
        self.path = Path(path)
        folder = self.path.parent
        if not folder.is_dir():
            raise InputError(f"{option} {self.path}: folder {folder} does not exist")
        if self.path.is_dir():
            raise InputError(f"{option} {self.path}: is a folder")
        options = MCAPWriteOptions(compression=MCAPCompression.Zstd, profile=PROFILE,
                                   compression_threads=0)
        try:
            self._writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=context,
                                              writer_options=options)
        except Exception as exc:  # foxglove raises its own error types for I/O failures
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise InputError(f"{option} {self.path}: cannot be written ({reason})") from None
        self._flush_due = FLUSH_PERIOD
        self._closed = False

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """Write the scenario metadata."""
        self._writer.write_metadata("scenario", scenario_metadata(scenario, controller, config))

    def on_step(self, info: StepInfo) -> None:
        """Close the current chunk once per second of simulated time."""
        if info.time >= self._flush_due:
            self._writer.flush()
            self._flush_due += FLUSH_PERIOD

    def on_end(self, outcome: Outcome) -> None:
        """Write the outcome and finish the file: summary, indexes, footer."""
        self._writer.write_metadata("outcome", outcome_metadata(outcome))
        self.close()

    def close(self) -> None:
        """Finish the file; safe to call twice."""
        if not self._closed:
            self._closed = True
            self._writer.close()
