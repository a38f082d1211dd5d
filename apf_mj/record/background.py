"""Recording in a process of its own: the run hands each update over as a row of numbers.

Building an update's messages (some 40 Foxglove objects and seven logs) costs the run's process
more than the update itself. When a run only records to a file (no live viewer, no cameras),
:class:`BackgroundRecording` copies each update into a row (:class:`~apf_mj.record.row.Capture`)
and sends the rows, a batch at a time, to a recording process, which builds the messages from
them (:meth:`Publisher.publish <apf_mj.record.publisher.Publisher.publish>`) and writes the
file: the same code on the same numbers, so the same messages, on another core. The pipe
between them holds a few batches; a recording process that falls behind makes the run wait
instead of filling memory.

The run's process owns the file: it checks it, creates and locks ``<name>.partial`` and moves
it into place once the recording process has finished it. How a recording ends:

- The run ends (reached, stuck, stopped by SIGTERM or Ctrl-C...): the outcome is sent, the
  recording process writes it, closes the file and answers; the file gets its name.
- The run's process dies outright: the recording process sees the pipe close and finishes the
  file, which stays ``<name>.partial`` (with every update sent, and no outcome).
- The recording process ignores SIGINT, SIGTERM and SIGHUP: a Ctrl-C in a terminal (or its
  closing) reaches every process of the group, and the run's process ends the recording as it
  ends the run.
- The recording process dies: the run goes on; its end reports the recording as failed, and
  what was written stays in the partial file.
"""

from __future__ import annotations

import atexit
import multiprocessing
import os
import signal
import weakref
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from multiprocessing import reduction
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from apf_mj.errors import InputError
from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Controller
from apf_mj.outputs import OutputFile
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import StepInfo
from apf_mj.sim.outcome import Outcome

BATCH = 25
"""Updates sent to the recording process at a time (half a second at 50 Hz)."""
START_TIMEOUT = 60.0
"""Longest wait for the recording process to open the file [s] (it imports the SDK first)."""
END_TIMEOUT = 120.0
"""Longest wait for the recording process to finish the file once the run has ended [s]."""


def _context() -> Any:
    """Processes started from a server forked early, with the recording modules loaded.

    A fork of the run's process itself could inherit threads mid-lock (the SDK's, numba's);
    the server is a fresh interpreter, and forking it costs milliseconds instead of the seconds
    a fresh interpreter takes per recording.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["apf_mj.record.background", "apf_mj.record.publisher",
                                    "apf_mj.record.writer"])
    return context


STOPPING = {signal.SIGINT, signal.SIGTERM, *(
    [signal.SIGHUP] if hasattr(signal, "SIGHUP") else [])}
"""The signals that end the run, never the recording process: the run's process ends it."""


@contextmanager
def _deaf_children() -> Iterator[None]:
    """Processes started inside are deaf to :data:`STOPPING` from their first instant.

    The fork server imports the recording modules before it ignores SIGINT itself, and a
    Ctrl-C to the process group (or a closed terminal's SIGHUP) then would break it. The
    signals are blocked in this thread while it starts, and a child keeps the mask: they wait
    in it until the recording process ignores them. This process keeps its handlers, so a
    signal that comes meanwhile still ends the run (an ignored one, as before, was lost).
    """
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOPPING)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class NoRecordingProcess(InputError):
    """No recording process could be started; the file itself may be fine."""


class BackgroundRecording:
    """A run observer that records to an MCAP file from a process of its own.

    Attributes:
        path: The file the recording ends up in.
        partial: The file being written until the run ends.
    """

    def __init__(self, path: Path, label: str = "recording", overwrite: bool = False,
                 inputs: Sequence[Path] = ()) -> None:
        """Check ``path``, create its partial file and start the process that writes it.

        Raises:
            InputError: As :class:`~apf_mj.record.writer.McapRecording`: the file must not or
                cannot be written.
            NoRecordingProcess: No process could be started (the partial file is removed).
        """
        self.path = Path(path)
        self.label = label
        self._output = OutputFile(self.path, overwrite, inputs, label)
        self.partial = self._output.partial
        self._failure: str | None = None
        self._done = False
        self._process: Any = None
        try:
            self._start()
        except BaseException:
            # Interrupted or refused: the recording process must be gone before its file is.
            self._stop_process(grace=0.0)
            self._output.discard()
            raise

    def _start(self) -> None:
        try:
            context = _context()
            here, there = context.Pipe()
            self._pipe: Connection = here
            self._process = context.Process(
                target=_serve, args=(there, str(self.partial), str(self.path), self.label),
                name="apf-mj recording")
            with _deaf_children():
                self._process.start()
        except (OSError, EOFError, AssertionError) as exc:
            # No process to be had (too many processes or open files, no room for the fork
            # server's socket, a fork server that failed at its start).
            raise NoRecordingProcess(f"{self.label} {self.path}: no recording process "
                                     f"({getattr(exc, 'strerror', None) or exc})") from None
        there.close()
        # Should the run's process end without ending the run (an error), its pipe closes at
        # exit, before multiprocessing waits for the recording process, which then finishes
        # the file as it is and ends (a daemon would be sent SIGTERM, which it ignores). The
        # exit hook is registered now, after multiprocessing's own, so it runs first (exit
        # hooks run last in, first out); a weakref finalizer's own exit hook may have been
        # registered before multiprocessing's, by whatever made the process's first one.
        self._closer = weakref.finalize(self, here.close)
        atexit.register(self._closer)
        # The recording process shares the partial file's lock: while it writes, no other
        # writer takes the file over, even once the run's process is gone.
        try:
            reduction.send_handle(here, self._output.fd, self._process.pid)
        except OSError as exc:
            raise NoRecordingProcess(f"{self.label} {self.path}: no recording process "
                                     f"({exc.strerror or exc})") from None
        if not here.poll(START_TIMEOUT):
            raise NoRecordingProcess(f"{self.label} {self.path}: the recording process did "
                                     "not start")
        try:
            answer = here.recv()
        except (EOFError, OSError):
            raise NoRecordingProcess(f"{self.label} {self.path}: the recording process ended "
                                     "at its start") from None
        if answer is not None:  # the file cannot be written
            raise InputError(answer)

    def _stop_process(self, grace: float = 5.0) -> None:
        """Close the pipe and wait ``grace`` [s] for the recording process to end; then kill it."""
        if not self._let_go():
            return  # none was started
        self._process.join(grace)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()

    def _let_go(self) -> bool:
        """Close the pipe, after which the recording process ends; whether one was started."""
        if self._process is None or self._process.pid is None:
            return False
        pipe = getattr(self, "_pipe", None)
        if pipe is not None:
            pipe.close()
        closer = getattr(self, "_closer", None)
        if closer is not None:
            atexit.unregister(closer)
        return True

    @property
    def failure(self) -> str | None:
        """Why the recording could not be written to the end, one line; None if it was."""
        return self._failure

    def _send(self, message: tuple) -> None:
        if self._failure is not None:
            return
        try:
            self._pipe.send(message)
        except OSError:  # the recording process died
            self._failure = (f"{self.label} {self.path}: the recording process ended during "
                             f"the run; what was written is in {self.partial}")

    def discard(self) -> None:
        """Stop and remove the partial file of a run that never started or that failed."""
        self._done = True
        self._stop_process()
        self._output.discard()

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """Send the run's description; the recording process starts its topics."""
        from apf_mj.record.estimate_scene import SLOTS, sight_of
        from apf_mj.record.row import Capture, UpdateLayout
        from apf_mj.record.scenario import RecordedScenario

        robot = scenario.robot
        recorded = RecordedScenario.of(scenario)  # kilobytes to send, where the model is megabytes
        bodies = recorded.robot_scene.bodies
        mocap = np.array([m.mocap for m in recorded.movers], dtype=int)
        sight = sight_of(controller)
        layout = UpdateLayout(len(bodies), len(robot.ray_adr), len(mocap),
                              SLOTS if sight is not None else 0)
        self._capture = Capture(robot, bodies, layout, BATCH, mocap, sight)
        self._modes: list[str] = []
        self._send(("start", recorded, controller, config))

    def on_step(self, info: StepInfo) -> None:
        """Copy the update into the batch; a full batch goes to the recording process."""
        self._capture(info, len(self._modes))
        self._modes.append(info.command.mode)
        if len(self._modes) == BATCH:
            self._flush()

    def _flush(self) -> None:
        if self._modes:
            self._send(("rows", self._capture.rows[:len(self._modes)].tobytes(), self._modes))
            self._modes = []

    def on_end(self, outcome: Outcome) -> None:
        """Send the rest and the outcome; wait for the file to be finished, move it in place."""
        if self._done:
            return
        self._done = True
        self._flush()
        self._send(("end", outcome))
        answer: str | None = None
        finished = False
        if self._failure is None:
            try:
                finished = self._pipe.poll(END_TIMEOUT)
                answer = self._pipe.recv() if finished else None
            except (EOFError, OSError):
                finished = False
            if not finished:
                self._failure = (f"{self.label} {self.path}: the recording process ended "
                                 f"or stopped before the file was finished; what was written "
                                 f"is in {self.partial}")
        if finished:
            # The file is whole: the process, its work done, ends on its own. Its exit (10 ms,
            # the unmapping of a large process) is not waited for; multiprocessing reaps it when
            # the next process starts, or at this one's exit.
            self._let_go()
        else:
            self._stop_process(grace=0.0)
        from apf_mj.record.writer import commit

        self._failure = commit(self._output, self._failure or answer)


def _serve(pipe: Connection, partial: str, target: str, label: str) -> None:
    """The recording process's main: deaf to SIGINT, SIGTERM and SIGHUP, it :func:`record` s."""
    for stopping in STOPPING:
        signal.signal(stopping, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOPPING)  # blocked since its start
    record(pipe, partial, target, label)


def record(pipe: Connection, partial: str, target: str, label: str) -> None:
    """Open ``partial``, then write what ``pipe`` brings until the run's end.

    The pipe first brings the descriptor of the partial file that holds its lock, kept open
    until the file is finished. Answers once when the file is open (None, or why it cannot
    be), and once when the run's end has been written (None, or why writing failed).
    """
    try:
        lock = reduction.recv_handle(pipe)  # the partial file's, shared with the run's process
    except (EOFError, OSError):
        return  # the run's process is gone already
    try:
        _record(pipe, partial, target, label)
    except (BrokenPipeError, ConnectionResetError):
        pass  # the run's process is gone: what was written stays in the partial file
    finally:
        os.close(lock)


def _record(pipe: Connection, partial: str, target: str, label: str) -> None:
    import foxglove

    from apf_mj.record.publisher import Publisher
    from apf_mj.record.writer import McapFile, outcome_metadata, scenario_metadata

    context = foxglove.Context()
    try:
        file = McapFile(Path(partial), context, Path(target), label)
    except InputError as exc:
        pipe.send(str(exc))
        return
    pipe.send(None)
    publisher = Publisher(context)
    size = 0
    try:
        while True:
            message = pipe.recv()
            kind = message[0]
            if kind == "start":
                scenario, controller, config = message[1:]
                publisher.on_start(scenario, controller, config)
                file.metadata("scenario", scenario_metadata(scenario, controller, config))
                size = publisher.layout.size
            elif kind == "rows":
                rows = np.frombuffer(message[1]).reshape(-1, size)
                for values, ranges, mode in zip(rows.tolist(), publisher.ranges_of(rows),
                                                message[2], strict=True):
                    publisher.publish(values, mode, ranges)
                    file.tick(values[0])
            elif kind == "end":
                publisher.on_end(message[1])
                file.metadata("outcome", outcome_metadata(message[1]))
                file.close()
                pipe.send(file.failure)
                return
    except EOFError:  # the run's process is gone: keep what came
        file.close()
