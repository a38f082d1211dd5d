"""``apf-mj sweep``'s plan: every combination of parameter values x method x world x seed.

A sweep is planned up front: each run has an id made of its world, method, parameter values
and seed, and is a :class:`~apf_mj.bench.jobs.Job` as in ``apf-mj bench``. The runs go to an
executor (:mod:`apf_mj.bench.executors`); :mod:`apf_mj.bench.pairs` writes what they gave, and
:mod:`apf_mj.bench.resume` finishes a sweep that was stopped.
"""

from __future__ import annotations

import itertools
import math
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from apf_mj.bench import jobs
from apf_mj.errors import InputError, ParameterError
from apf_mj.model.world import Pose2D, load_scenario
from apf_mj.nav.methods import Settings, check_method, robot_settings
from apf_mj.nav.params import is_number, meant_as, plain_number, shown_number
from apf_mj.sim.config import RunConfig

MAX_RUNS = 1_000_000
"""Most runs a sweep may plan: each is held in memory, and the plan is made before any run."""
START_JITTER = (0.1, 0.1, 0.2)
"""Largest start offset of a seeded run: x [m], y [m], yaw [rad]; seed 0 starts as planned."""

_Pair = tuple[str, str | None]
"""Two swept parameters' names (the second ``None`` when only one is swept)."""


@dataclass(frozen=True)
class Grid:
    """Parameter values to sweep: a name and its values per axis, in the order given."""

    axes: tuple[tuple[str, tuple[float, ...]], ...]

    @classmethod
    def parse(cls, texts: Sequence[str]) -> Grid:
        """Parse ``--grid NAME=V1,V2,...`` options.

        Raises:
            InputError: A malformed option, an unknown or repeated name, or a bad value; the
                message names the option.
        """
        known = Settings().values()
        axes: list[tuple[str, tuple[float, ...]]] = []
        for text in texts:
            name, sep, values = text.partition("=")
            name = name.strip()
            if not sep or not name or not values.strip():
                raise InputError(f"{text!r}: expected NAME=V1,V2,...")
            if name not in known:
                raise InputError(f"{text!r}: unknown parameter {name!r}"
                                 f"{meant_as(name, known, False)}")
            if name in dict(axes):
                raise InputError(f"{text!r}: {name} is swept twice")
            try:
                for v in values.split(","):
                    float(plain_number(v))
            except ValueError:
                raise InputError(f"{text!r}: values must be numbers, got "
                                 f"{shown_number(values)}") from None
            try:  # each as the setting takes it: a whole number's digits exactly, past 2**53
                numbers = tuple(Settings().with_values({name: v}).values()[name]
                                for v in values.split(","))
            except ParameterError as exc:
                raise InputError(f"{text!r}: {exc}") from None
            if len(set(numbers)) != len(numbers):
                raise InputError(f"{text!r}: a value is repeated")
            axes.append((name, numbers))
        if not axes:
            raise InputError("a sweep needs at least one parameter NAME=V1,V2,...")
        return cls(tuple(axes))

    @property
    def names(self) -> tuple[str, ...]:
        """The swept parameters' names."""
        return tuple(name for name, _ in self.axes)

    @property
    def size(self) -> int:
        """How many combinations of values there are (counted, not made)."""
        return math.prod(len(values) for _, values in self.axes)

    def points(self) -> list[dict[str, float]]:
        """Every combination of values, the last axis varying fastest."""
        return [dict(zip(self.names, values, strict=True))
                for values in itertools.product(*(v for _, v in self.axes))]

    def pairs(self) -> list[_Pair]:
        """Every two swept parameters, in order; the one alone when only one is swept."""
        return list(itertools.combinations(self.names, 2)) or [(self.names[0], None)]

    def to_dict(self) -> dict[str, list[float]]:
        """The grid as JSON-ready values."""
        return {name: list(values) for name, values in self.axes}


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep (picklable; also what a Ray task receives).

    Attributes:
        run_id: ``world|method|name=value|...|seed=N``, unique in the sweep.
        job: What to run.
        params: The swept parameters' values.
        seed: Seed of the start offset; 0 starts at the world's start.
    """

    run_id: str
    job: jobs.Job
    params: tuple[tuple[str, float], ...]
    seed: int


def seeded_start(start: Pose2D, world: str, seed: int) -> Pose2D:
    """The start of run ``seed`` in ``world``: the same offset wherever it is computed."""
    if seed == 0:
        return start
    rng = np.random.default_rng([zlib.crc32(world.encode()), seed])
    dx, dy, dyaw = rng.uniform(-1.0, 1.0, 3) * np.array(START_JITTER)
    return Pose2D(start.x + float(dx), start.y + float(dy),
                  math.remainder(start.yaw + float(dyaw), 2 * math.pi))


@dataclass(frozen=True)
class Plan:
    """Everything that defines a sweep's runs (saved as ``sweep.json``).

    Attributes:
        worlds: World files.
        robot: Robot file.
        methods: Method names.
        grid: The swept parameters.
        seeds: Runs per combination, seeds 0..N-1.
        base: Settings every run starts from (profile and ``--set``), by name.
        time_limit: Simulated time limit of each run [s].
        record: Whether each run records an MCAP file.
    """

    worlds: tuple[Path, ...]
    robot: Path
    methods: tuple[str, ...]
    grid: Grid
    seeds: int = 1
    base: tuple[tuple[str, float], ...] = ()
    time_limit: float = RunConfig().time_limit
    record: bool = False

    def __post_init__(self) -> None:
        total = len(self.worlds) * self.grid.size * len(self.methods) * self.seeds
        if total > MAX_RUNS:
            raise InputError(f"sweep: {len(self.worlds)} worlds x {self.grid.size:,} parameter "
                             f"sets x {len(self.methods)} methods x {self.seeds:,} seeds = "
                             f"{total:,} runs; at most {MAX_RUNS:,} are planned at once")

    def check_values(self) -> None:
        """Check a plan read back (``sweep.json``) as the command line checks what it takes.

        Raises:
            ParameterError: An unknown method or parameter, a value out of its range, a bad
                time limit, or fewer than 1 seed.
        """
        if self.seeds < 1 or not self.methods:
            raise ParameterError(f"{self.seeds} seeds and {len(self.methods)} methods: give at "
                                 "least 1 of each")
        if not self.worlds:
            raise ParameterError("no worlds: a sweep runs in at least one")
        if not self.grid.axes:
            raise ParameterError("no parameter swept: a sweep sweeps at least one")
        for name, values in self.grid.axes:
            if not values or len(set(values)) != len(values):
                fault = "a value is repeated" if values else "no values"
                raise ParameterError(f"grid {name}: {fault}, in {list(values)}")
        for method in self.methods:
            check_method(method)
        RunConfig(time_limit=self.time_limit)
        Settings().with_values(dict(self.base))
        for name, values in self.grid.axes:
            for value in values:
                Settings().with_values({name: value})

    def runs(self, out: Path) -> list[SweepRun]:
        """Every run, in a fixed order; recordings (if any) go under ``out/recordings``.

        Raises:
            InputError: Two worlds share a name, so their runs could not be told apart.
        """
        config = RunConfig(time_limit=self.time_limit)
        planned: list[SweepRun] = []
        names: dict[str, Path] = {}
        for world in self.worlds:
            scenario = load_scenario(world, self.robot)
            if scenario.name in names:
                raise InputError(f"sweep: worlds {names[scenario.name]} and {world} are both "
                                 f"named {scenario.name!r}")
            names[scenario.name] = world
            for point in self.grid.points():
                values = {**dict(self.base), **point}
                tag = "|".join(f"{k}={_shown(v)}" for k, v in point.items())
                try:
                    Settings().with_values(values)  # each value was valid; is their combination?
                except ParameterError as exc:
                    raise ParameterError(f"grid point {tag.replace('|', ', ')}: {exc}") from None
                overrides = tuple(values.items())
                for method in self.methods:
                    for seed in range(self.seeds):
                        run_id = f"{scenario.name}|{method}|{tag}|seed={seed}"
                        record = out / "recordings" / (_file_name(run_id) + ".mcap") \
                            if self.record else None
                        job = jobs.Job(world, self.robot, method, overrides, config,
                                        start=seeded_start(scenario.start, scenario.name, seed),
                                        record=record)
                        planned.append(SweepRun(run_id, job, tuple(point.items()), seed))
        return planned

    def settings(self) -> dict[str, float]:
        """Every setting by name as the robot runs with :attr:`base`, for the report.

        The robot file's in their place (:func:`~apf_mj.nav.methods.robot_settings`, as
        loaded in the first world); each run replaces the grid's names with its point's.
        """
        robot = load_scenario(self.worlds[0], self.robot).robot
        return robot_settings(robot, Settings().with_values(dict(self.base))).values()

    def to_dict(self) -> dict[str, object]:
        """JSON-ready, for :meth:`from_dict`."""
        return {"worlds": [str(w) for w in self.worlds], "robot": str(self.robot),
                "methods": list(self.methods), "grid": self.grid.to_dict(),
                "seeds": self.seeds, "base": dict(self.base), "time_limit": self.time_limit,
                "record": self.record}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Plan:
        """The plan :meth:`to_dict` saved, each value of the type it was saved as.

        Raises:
            KeyError: A key is missing.
            ParameterError: A value of another type: a number as a string (``"2"``), a
                ``record`` of ``"false"`` (which would be true), a list that is a string.
        """
        if not isinstance(data, Mapping):
            raise ParameterError(f"a JSON object of the plan's keys, not {type(data).__name__}")

        def typed(label: str, value: Any, ok: Callable[[Any], bool], what: str) -> Any:
            if not ok(value):
                raise ParameterError(f"{label} must be {what}, got {value!r}")
            return value

        def texts(v: Any) -> bool:
            return isinstance(v, list) and all(isinstance(t, str) and t for t in v)

        def numbers(v: Any) -> bool:
            return isinstance(v, list) and all(is_number(n) for n in v)

        grid = typed("grid", data["grid"], lambda v: isinstance(v, dict), "an object")
        axes = tuple((name, tuple(typed(f"grid {name}", values, numbers, "a list of numbers")))
                     for name, values in grid.items())
        worlds = typed("worlds", data["worlds"], texts, "a list of paths")
        base = typed("base", data["base"], lambda v: isinstance(v, dict), "an object")
        return cls(tuple(Path(w) for w in worlds),
                   Path(typed("robot", data["robot"], lambda v: isinstance(v, str) and v != "",
                              "a path")),
                   tuple(typed("methods", data["methods"], texts, "a list of methods")),
                   Grid(axes),
                   typed("seeds", data["seeds"], lambda v: is_number(v) and isinstance(v, int),
                         "a whole number"),
                   tuple((name, typed(f"base {name}", value, is_number, "a number"))
                         for name, value in _chosen(base).items()),
                   float(typed("time_limit", data["time_limit"], is_number, "a number")),
                   typed("record", data["record"], lambda v: isinstance(v, bool),
                         "true or false"))


def _chosen(base: dict[str, Any]) -> dict[str, Any]:
    """A saved plan's base settings, as :meth:`Settings.overrides` gives them.

    A plan saved before runs named the settings they were given held every setting; its runs
    took a robot file's setting wherever theirs was the default, so those are dropped here,
    and a resumed sweep runs as it began.
    """
    default = Settings().values()
    if base.keys() != default.keys():
        return base
    return {name: value for name, value in base.items() if value != default[name]}


def _shown(value: float) -> str:
    """``value`` as a run's tag names it: ``:g``'s short form where that is ``value`` exactly.

    Else its digits in full: ``:g`` keeps six, and two values of a grid that share them
    (``noise_seed=1000001,1000002``) would give their runs one name.
    """
    short = f"{value:g}"
    return short if float(short) == value else repr(value)


def _file_name(run_id: str) -> str:
    return "".join(c if c.isalnum() or c in "-_.=" else "_" for c in run_id)
