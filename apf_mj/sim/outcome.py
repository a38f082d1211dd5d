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
    """The summary of one run. Distances in metres, times in seconds."""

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

    @property
    def reached(self) -> bool:
        """Whether the goal was reached."""
        return self.status == Status.REACHED.value

    def to_dict(self) -> dict[str, object]:
        """The outcome as plain JSON-ready values, ``reached`` included."""
        return {"status": self.status, "reached": self.reached, **{
            k: v for k, v in asdict(self).items() if k != "status"}}
