"""Recording a run to an MCAP file with foxglove-sdk (protobuf messages, zstd chunks).

:class:`McapRecording` opens the file when it is made, so a bad output path fails before the run
starts. It closes the current chunk every second of simulated time, so a killed process loses at
most that much; a Ctrl-C or SIGTERM ends the run normally and the file gets its summary and index.
The file is written under ``<name>.partial`` and gets its name when the run ends, so a killed
run leaves ``<name>.partial``: ``apf-mj recover <name>.partial <name>`` salvages it.
MCAP metadata holds the scenario (``scenario``) and, once the run ends, its outcome (``outcome``).
"""

from __future__ import annotations

import datetime as dt
import json
from collections.abc import Callable, Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import TYPE_CHECKING

import foxglove
import mujoco
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from apf_mj._version import __version__
from apf_mj.errors import InputError
from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Controller
from apf_mj.outputs import OutputFile, partial_path, write_reason
from apf_mj.record import definitions
from apf_mj.record.definitions import DefinitionCopier
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import StepInfo
from apf_mj.sim.outcome import CONTEXT_FIELDS, Outcome

if TYPE_CHECKING:
    from apf_mj.record.scenario import RecordedScenario

FLUSH_PERIOD = 1.0
"""Sim time between chunk flushes: the most a killed run loses [s]."""
PROFILE = "apf_mj"


def default_path(folder: Path, world: str, method: str, now: dt.datetime | None = None) -> Path:
    """``folder/<UTC time>_<world>_<method>.mcap``, suffixed ``-2``, ``-3``... if taken.

    A name is taken if the file or its partial file (a run writing it now) exists.
    """
    now = now or dt.datetime.now(dt.UTC)
    stem = f"{now:%Y%m%dT%H%M%SZ}_{world}_{method}"
    path = folder / f"{stem}.mcap"
    n = 2
    while path.exists() or partial_path(path).exists():
        path = folder / f"{stem}-{n}.mcap"
        n += 1
    return path


def _package_version(name: str) -> str:
    try:
        return version(name)
    except PackageNotFoundError:
        return "unknown"


def scenario_metadata(scenario: Scenario | RecordedScenario, controller: Controller,
                      config: RunConfig) -> dict:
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
    """The outcome as MCAP metadata: how the run went, every field as JSON text.

    What ran is in the ``scenario`` metadata already, and where it was recorded is the file.
    """
    return {key: json.dumps(value) for key, value in outcome.to_dict().items()
            if key not in CONTEXT_FIELDS}


class McapFile:
    """The MCAP file that the messages logged to a Foxglove context are written to.

    It writes a file it does not own: whoever made the file (:class:`McapRecording`, or a
    recording in another process, :mod:`~apf_mj.record.background`) moves it into place. A
    write that fails (a full disk) stops the writing: :attr:`failure` says why, and what was
    written stays in the file.

    Attributes:
        failure: Why writing failed, one line; None while all is well.
    """

    def __init__(self, partial: Path, context: foxglove.Context, target: Path,
                 label: str = "recording") -> None:
        """Open ``partial`` for writing the messages logged to ``context``.

        Args:
            partial: The file to write.
            context: The Foxglove context whose messages are written.
            target: The file the recording ends up in, for messages.
            label: How messages name the file.

        Raises:
            InputError: The file cannot be written.
        """
        self.partial, self.target, self.label = Path(partial), Path(target), label
        self.failure: str | None = None
        options = MCAPWriteOptions(compression=MCAPCompression.Zstd, profile=PROFILE,
                                   compression_threads=0)
        try:
            self._writer = foxglove.open_mcap(self.partial, allow_overwrite=True,
                                              context=context, writer_options=options)
        except Exception as exc:  # foxglove raises its own error types for I/O failures
            raise InputError(f"{label} {self.target}: cannot be written "
                             f"({write_reason(exc)})") from None
        self._flush_due = FLUSH_PERIOD
        self._copier = DefinitionCopier(self.partial)
        self.closed = False

    def _guard(self, action: Callable[[], object]) -> None:
        """Do ``action`` unless writing has failed; a failure closes the file."""
        if self.failure is not None:
            return
        try:
            action()
        except Exception as exc:  # OSError from Python, foxglove's errors from Rust
            # The SDK's "I/O error from writing" hides the cause; the file shows it.
            self.failure = (f"{self.label} {self.target}: writing failed "
                            f"({write_reason(exc, self.partial)}); what was written is in "
                            f"{self.partial}")
            self.close_quietly()

    def close_quietly(self) -> None:
        """Close the writer once, ignoring its errors."""
        if not self.closed:
            self.closed = True
            try:
                self._writer.close()
            except Exception:  # noqa: S110 - a failure is already recorded, or the file goes
                pass

    def metadata(self, name: str, values: dict[str, str]) -> None:
        """Write a metadata record ``name``."""
        self._guard(lambda: self._writer.write_metadata(name, values))

    def tick(self, time: float) -> None:
        """Close the current chunk once per second of simulated ``time`` [s].

        The schemas and channels the closed chunks defined are copied into a metadata record
        of their own (:mod:`~apf_mj.record.definitions`): should a damaged chunk take them
        along, the later chunks' messages keep their channels.
        """
        if time >= self._flush_due:
            self._flush_due += FLUSH_PERIOD
            self._guard(self._writer.flush)
            self._guard(self._copy_definitions)

    def _copy_definitions(self) -> None:
        new = self._copier.new()
        if new:
            self._writer.write_metadata(definitions.NAME, new)

    def close(self) -> None:
        """Finish the file (summary, indexes, footer); :attr:`failure` says if it is whole."""
        if not self.closed:
            self._guard(self._writer.close)
            self.closed = True


class McapRecording:
    """A run observer that owns the MCAP file of a Foxglove context.

    The file is written as ``<path>.partial`` (see :mod:`apf_mj.outputs`) and moved to
    ``path`` when the run ends; a run killed outright leaves the partial file, a torn MCAP file
    that :func:`apf_mj.record.reader.recover` salvages. A write that fails during the run (a
    full disk) stops the recording, not the run: :attr:`failure` says why, and what was written
    stays in the partial file.

    Attributes:
        path: The file the recording ends up in.
        partial: The file being written until the run ends.
    """

    def __init__(self, path: Path, context: foxglove.Context, label: str = "recording",
                 overwrite: bool = False, inputs: Sequence[Path] = ()) -> None:
        """Open ``path`` for writing the messages logged to ``context``.

        Args:
            path: The MCAP file to write.
            context: The Foxglove context whose messages are recorded.
            label: How messages name the file.
            overwrite: Whether an existing regular file at ``path`` may be replaced.
            inputs: Files the run reads, which ``path`` must not be.

        Raises:
            InputError: The folder is missing, the path is a folder, an input, not a regular
                file, exists (without ``overwrite``), is being written by another process, or
                cannot be written.
        """
        self.path = Path(path)
        self._output = OutputFile(self.path, overwrite, inputs, label)
        self.partial = self._output.partial
        try:
            self._file = McapFile(self.partial, context, self.path, label)
        except InputError:
            self._output.discard()
            raise
        self._failure: str | None = None
        self._done = False

    @property
    def failure(self) -> str | None:
        """Why the recording could not be written to the end, one line; None if it was."""
        return self._failure or self._file.failure

    def discard(self) -> None:
        """Stop and remove the partial file of a run that never started or that failed."""
        self._done = True
        self._file.close_quietly()
        self._output.discard()

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """Write the scenario metadata."""
        self._file.metadata("scenario", scenario_metadata(scenario, controller, config))

    def on_step(self, info: StepInfo) -> None:
        """Close the current chunk once per second of simulated time."""
        self._file.tick(info.time)

    def on_end(self, outcome: Outcome) -> None:
        """Write the outcome, finish the file (summary, indexes, footer) and move it in place."""
        self._file.metadata("outcome", outcome_metadata(outcome))
        self.close()

    def tick(self, time: float) -> None:
        """Close the current chunk once per second of simulated time ``time`` [s]."""
        self._file.tick(time)

    def metadata(self, name: str, values: dict[str, str]) -> None:
        """Write a metadata record ``name`` of ``values``."""
        self._file.metadata(name, values)

    def close(self) -> None:
        """Finish the file and move it into place; safe to call twice."""
        if self._done:
            return
        self._done = True
        self._file.close()
        self._failure = commit(self._output, self._file.failure)


def commit(output: OutputFile, failure: str | None) -> str | None:
    """Move a finished ``output`` into place unless writing it failed; the failure, if any.

    A file whose writing failed stays partial, its lock released.
    """
    if failure is not None:
        output.release()
        return failure
    try:
        output.commit()
    except InputError as exc:
        return str(exc)
    return None
