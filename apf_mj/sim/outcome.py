"""How a run ended: its status and the outcome a run gives back."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import StrEnum


class Status(StrEnum):
    """How a run ended."""

    REACHED = "reached"
    COLLISION = "collision"
    TIMEOUT = "timeout"
    STUCK = "stuck"
    DIVERGED = "diverged"
    INTERRUPTED = "interrupted"


@dataclass(frozen=True)
class Outcome:
    """The summary of one run. Distances in metres, times in seconds.

    The last four are None where they do not apply, and then left out of :meth:`to_dict`:
    ``at_fault`` is set for a collision (False when the robot stood still as something ran
    into it: both wheels under :data:`~apf_mj.sim.episode.STOPPED` at the contact); the
    three measures of movers (:mod:`apf_mj.sim.moving`) in a world that has them.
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

    @property
    def reached(self) -> bool:
        """Whether the goal was reached."""
        return self.status == Status.REACHED.value

    def to_dict(self) -> dict[str, object]:
        """The outcome as plain JSON-ready values, ``reached`` included."""
        return {"status": self.status, "reached": self.reached, **{
            k: v for k, v in asdict(self).items()
            if k != "status" and not (k in OPTIONAL and v is None)}}


OPTIONAL = ("at_fault", "min_mover_distance", "min_person_distance", "time_near_person")
"""Fields of :class:`Outcome` left out of its dict where they are None."""
