"""The record of one scored run, typed until it is written out."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields

from apf_mj.nav.params import is_number


@dataclass(frozen=True)
class RunRecord:
    """One run of a bench or sweep: its outcome, scored against the known world.

    Distances in metres, times in seconds. :meth:`to_dict` gives the plain values that
    ``runs.json``, ``runs.csv`` and the reports are written from.

    Attributes:
        status: How the run ended (``reached``, ``collision``, ``stuck``, ``timeout``,
            ``diverged``, ``interrupted``, or ``error`` when it could not run).
        reached: Whether the goal was reached.
        sim_time: Simulated time at the end [s].
        iterations: Controller updates.
        path_length: Length of the path driven [m].
        min_clearance: Smallest exact clearance from the footprint [m]; None without obstacles.
        final_distance: Distance to the goal at the end [m].
        wall_time: Wall-clock time of the run [s].
        realtime_factor: Simulated per wall-clock second [-].
        world: The world's name in reports.
        method: The method.
        perception: ``rangefinder`` or ``oracle``.
        detail: Why the run ended, in words.
        shortest_path: The shortest collision-free path for the robot [m]; None if none.
        path_ratio: ``path_length`` over the shortest path, for a run that reached [-].
        heading_change_per_m: Total turning over the path length [rad/m].
        yaw_reversals: Sign changes of the commanded yaw rate.
        diagnosis: What a failed run looked like (``local minimum``, ``oscillation``, ...).
        escapes: How often the controller started an escape.
        trail: Positions along the path, for pictures [m].
        start: Start pose (x, y, yaw) [m, m, rad].
        goal: Goal (x, y) [m].
        world_file: The world file.
        barn: Whether the BARN protocol scored the run (then the next three are set).
        optimal_time: BARN's optimal time of the world [s].
        barn_time: The run's time from when it had moved 0.1 m, as BARN times it [s].
        score: BARN's score of the run [-].
        at_fault: For a collision, whether the robot was moving (not standing still) [-].
        min_mover_distance: Least distance to a mover, in a world with movers [m].
        min_person_distance: Least distance to a person, in a world with people [m].
        time_near_person: Time within 0.5 m of a person, in a world with people [s].

    The last four are left out of :meth:`to_dict` where they are None.
    """

    status: str
    reached: bool
    sim_time: float
    iterations: int
    path_length: float
    min_clearance: float | None
    final_distance: float | None
    wall_time: float
    realtime_factor: float | None
    world: str
    method: str
    perception: str
    detail: str
    shortest_path: float | None = None
    path_ratio: float | None = None
    heading_change_per_m: float = 0.0
    yaw_reversals: int = 0
    diagnosis: str = ""
    escapes: int = 0
    trail: list[list[float]] = field(default_factory=list)
    start: list[float] | None = None
    goal: list[float] | None = None
    world_file: str = ""
    barn: bool = False
    optimal_time: float | None = None
    barn_time: float | None = None
    score: float | None = None
    at_fault: bool | None = None
    min_mover_distance: float | None = None
    min_person_distance: float | None = None
    time_near_person: float | None = None

    def to_dict(self) -> dict:
        """The record as plain JSON-ready values; the BARN fields only where BARN scored it."""
        skip = {"barn"} if self.barn else {"barn", "optimal_time", "barn_time", "score"}
        skip |= {name for name in MOVING if getattr(self, name) is None}
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in skip}


MOVING = ("at_fault", "min_mover_distance", "min_person_distance", "time_near_person")
"""Fields of a :class:`RunRecord` set only where they apply (a collision; a world with movers)."""


WALL_CLOCK = ("wall_time", "realtime_factor")
"""Fields of a :class:`RunRecord` that depend on the machine it ran on; a sweep leaves them out."""


_KINDS = {
    "str": lambda v: isinstance(v, str),
    "bool": lambda v: isinstance(v, bool),
    "int": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "float": is_number,
    "list[float]": lambda v: isinstance(v, list) and all(map(is_number, v)),
    "list[list[float]]": lambda v: isinstance(v, list) and all(
        isinstance(p, list) and all(map(is_number, p)) for p in v),
}
"""A check of a value read back from JSON for each kind of :class:`RunRecord` field."""


def record_problem(values: Mapping[str, object]) -> str | None:
    """What keeps ``values`` from being a record, in words; None if nothing does.

    ``values`` is a :meth:`RunRecord.to_dict` read back from a file: a field may be missing or
    of the wrong kind. Only the fields with defaults and the wall-clock ones (which a sweep
    leaves out) may be missing.
    """
    for f in fields(RunRecord):
        if f.name not in values:
            required = f.default is MISSING and f.default_factory is MISSING
            if required and f.name not in WALL_CLOCK:
                return f"no {f.name}"
            continue
        value = values[f.name]
        kind, _, optional = str(f.type).partition(" | ")
        if not (value is None and optional) and not _KINDS[kind](value):
            return f"{f.name} is {value!r}, not a{'n' if kind == 'int' else ''} {kind}" + (
                " or null" if optional else "")
    return None
