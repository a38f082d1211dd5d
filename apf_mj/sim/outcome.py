"""How a run ended: its status and the outcome a run gives back."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from apf_mj.nav.methods import Settings


class Status(StrEnum):
    """How a run ended."""

    REACHED = "reached"
    COLLISION = "collision"
    TIMEOUT = "timeout"
    STUCK = "stuck"
    DIVERGED = "diverged"
    INTERRUPTED = "interrupted"


CONTEXT_FIELDS = ("recording", "unfinished_recording", "world_file", "robot_file", "params",
                  "settings", "start", "goal")
"""The fields that say what ran and where it went, rather than how it went."""


@dataclass(frozen=True)
class Outcome:
    """The summary of one run, with the fields of ``apf-mj run --json``.

    Distances in metres, times in seconds. The run's own figures come first. Four of them
    (:data:`OPTIONAL`) are None where they do not apply, and then left out of :meth:`to_dict`:
    ``at_fault`` is set for a collision (False when the robot stood still as something ran
    into it: both wheels under :data:`~apf_mj.sim.episode.STOPPED` at the contact, or at the
    start of its period with a command to stand); the three
    measures of movers (:mod:`apf_mj.sim.moving`) in a world that has them. Then what ran
    (:data:`CONTEXT_FIELDS`): the files, the settings by name (``params`` is the field's part of
    them) and the start pose (x [m], y [m], yaw [rad]) and goal (x, y) [m]. :func:`apf_mj.run`
    fills the files, start and goal; :func:`apf_mj.simulate` and the command line also fill the
    recording and the settings (:meth:`with_settings`).
    """

    status: str
    sim_time: float
    iterations: int
    path_length: float
    min_clearance: float | None
    final_distance: float
    wall_time: float
    realtime_factor: float
    world: str
    method: str
    perception: str
    detail: str
    at_fault: bool | None = None
    min_mover_distance: float | None = None
    min_person_distance: float | None = None
    time_near_person: float | None = None
    recording: str | None = None
    unfinished_recording: str | None = None
    world_file: str | None = None
    robot_file: str | None = None
    params: dict[str, float] | None = field(default=None, hash=False)
    settings: dict[str, float] | None = field(default=None, hash=False)
    start: tuple[float, float, float] | None = None
    goal: tuple[float, float] | None = None

    def __str__(self) -> str:
        """One line, rounded as ``apf-mj run`` prints it (``repr`` keeps every digit)."""
        clearance = "n/a" if self.min_clearance is None else f"{self.min_clearance:.3f} m"
        return (f"{self.status}: {self.world} with {self.method} ({self.perception}) in "
                f"{self.sim_time:.2f} s, path {self.path_length:.2f} m, min clearance "
                f"{clearance}, final distance {self.final_distance:.3f} m"
                + (f" - {self.detail}" if self.detail else ""))

    @property
    def reached(self) -> bool:
        """Whether the goal was reached."""
        return self.status == Status.REACHED.value

    def to_dict(self) -> dict[str, object]:
        """The outcome as plain JSON-ready values, ``reached`` included."""
        return {"status": self.status, "reached": self.reached, **{
            k: v for k, v in asdict(self).items()
            if k != "status" and not (k in OPTIONAL and v is None)}}

    def with_settings(self, settings: Settings, recording: Path | None = None,
                      unfinished: Path | None = None) -> Outcome:
        """A copy that names the settings it ran with and where it was recorded.

        Args:
            settings: The settings the run was given.
            recording: The finished recording, if any.
            unfinished: The partial file of a recording that could not be finished, if any.
        """
        from apf_mj.nav.fields import ApfParams

        return replace(self, recording=None if recording is None else str(recording),
                       unfinished_recording=None if unfinished is None else str(unfinished),
                       params={f: getattr(settings.apf, f) for f in ApfParams.names()},
                       settings=settings.values())


OPTIONAL = ("at_fault", "min_mover_distance", "min_person_distance", "time_near_person")
"""Fields of :class:`Outcome` left out of its dict where they are None."""
