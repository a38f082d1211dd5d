"""The observers of one run that record or serve it: one place that wires them together.

Recording and the live view share one Foxglove context and one :class:`Publisher`, which builds
each update's messages once for both. A recording alone is written from a process of its own.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from apf_mj.sim.inbox import Inbox
from apf_mj.sim.loop import Observer


@dataclass(frozen=True)
class LiveOptions:
    """Where and how fast the live WebSocket server serves a run.

    Attributes:
        host: Address to listen on.
        port: Port to listen on; 0 picks a free one.
        speed: Simulated seconds per wall-clock second; 0 runs unpaced [-].
        end: The run's time limit, the extent of Foxglove's playback bar, which then pauses,
            resumes and changes the speed of the run; None for no playback control [s].
    """

    host: str = "127.0.0.1"
    port: int = 8765
    speed: float = 1.0
    end: float | None = None


@dataclass
class RunObservers:
    """The recording and live observers of a run, opened and ready.

    Attributes:
        observers: Hand these to :func:`apf_mj.sim.loop.run`, in this order.
        recording: The MCAP file being written, or None.
        live_port: The port the live server listens on, or None.
        inbox: The live viewers' requests (settings, goals): hand it to
            :func:`apf_mj.sim.loop.run` too; None without a live server.
    """

    observers: list[Observer] = field(default_factory=list)
    recording: Path | None = None
    live_port: int | None = None
    inbox: Inbox | None = None

    @property
    def failure(self) -> str | None:
        """Why the recording could not be written to the end, one line; None if it was."""
        failures = (getattr(o, "failure", None) for o in self.observers)
        return next((f for f in failures if f), None)

    def discard(self) -> None:
        """Remove the recording's partial file: the run stopped on an error, not at an end.

        A recording already finished (moved into place) stays.
        """
        for observer in self.observers:
            discard = getattr(observer, "discard", None)
            if discard is not None:
                discard()


def run_observers(record: Path | None = None, live: LiveOptions | None = None,
                  label: str = "recording", overwrite: bool = False,
                  inputs: Sequence[Path] = (), background: bool = False) -> RunObservers:
    """Open the recording at ``record`` and start the live server, as asked.

    Files and ports are opened now, so a bad path or a busy port fails before the run.
    ``label``, ``overwrite`` and ``inputs`` go to :class:`~apf_mj.record.writer.McapRecording`.
    With ``background``, a recording without a live server is written by a process of its own
    (:class:`~apf_mj.record.background.BackgroundRecording`): not for anything else that logs
    to the run's Foxglove context (cameras), and only from a program whose main module may be
    imported again (the ``apf-mj`` command; a script's work under ``if __name__ ==
    "__main__":``), as a process that multiprocessing starts imports it.

    Raises:
        InputError: The file cannot be written or the server cannot listen.
    """
    if record is None and live is None:
        return RunObservers()
    if record is not None and live is None and background:
        from apf_mj.record.background import BackgroundRecording, NoRecordingProcess

        try:
            recording = BackgroundRecording(record, label, overwrite, inputs)
            return RunObservers([recording], recording.path)
        except NoRecordingProcess:
            pass  # written in the run's process, then: the same file, only slower
    import foxglove

    from apf_mj.record.publisher import Publisher

    context = foxglove.Context()
    publisher = Publisher(context)
    result = RunObservers([publisher])
    if record is not None:
        from apf_mj.record.writer import McapRecording

        recorder = McapRecording(record, context, label, overwrite, inputs)
        result.observers.append(recorder)
        result.recording = recorder.path
    if live is not None:
        from apf_mj.record.live import LiveServer

        try:
            server = LiveServer(context, live.host, live.port, live.speed,
                                publisher=publisher, end=live.end)
        except BaseException:
            if record is not None:
                recorder.discard()  # nothing was recorded: leave no partial file behind
            raise
        result.observers.append(server)
        result.live_port = server.port
        result.inbox = server.inbox
    return result
