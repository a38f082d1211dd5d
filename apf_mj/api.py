"""The Python API in a few calls: one run, many runs batched, a bench.

>>> import apf_mj
>>> outcome = apf_mj.simulate(world="gnron", robot="jackal", method="escape")  # doctest: +SKIP
>>> outcome.status, outcome.path_length                                          # doctest: +SKIP

Worlds and robots are shipped names (``clutter``, ``diffbot``, ``jackal``) or files; settings
are the names ``--set`` takes on the command line (``eta``, ``rho0``, ...).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from apf_mj.bench.records import RunRecord
from apf_mj.model.resources import builtin_worlds, file_or_shipped, robot_path
from apf_mj.model.world import Pose2D, Scenario, load_scenario
from apf_mj.nav.methods import METHOD_NAMES, Settings, controller_for
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import Observer, run
from apf_mj.sim.outcome import Outcome


def _world(world: str | Path) -> Path:
    return file_or_shipped(str(world), builtin_worlds(), "world file", "built-in world")


def _settings(settings: Settings | Mapping[str, float] | None, profile: str | None) -> Settings:
    from apf_mj.profiles import load_profile

    base = load_profile(profile) if profile else Settings()
    if isinstance(settings, Settings):
        return settings
    return base.with_values(dict(settings or {}))


def scenario(world: str | Path = "clutter", robot: str | Path = "diffbot",
             start: Pose2D | tuple[float, float, float] | None = None,
             goal: tuple[float, float] | None = None) -> Scenario:
    """The compiled world with the robot at its start (a shipped name or a file for each)."""
    pose = Pose2D(*start) if isinstance(start, tuple) else start
    return load_scenario(_world(world), robot_path(robot), start=pose, goal=goal)


def simulate(
    world: str | Path = "clutter",
    robot: str | Path = "diffbot",
    method: str = "modified",
    *,
    settings: Settings | Mapping[str, float] | None = None,
    profile: str | None = None,
    record: str | Path | None = None,
    start: Pose2D | tuple[float, float, float] | None = None,
    goal: tuple[float, float] | None = None,
    config: RunConfig | None = None,
    observers: Sequence[Observer] = (),
) -> Outcome:
    """Run one scenario to its end, as ``apf-mj run`` does.

    Args:
        world: A shipped world's name or a world MJCF file.
        robot: A shipped robot's name (``diffbot``, ``jackal``) or a robot MJCF file.
        method: One of :data:`~apf_mj.nav.methods.METHOD_NAMES`.
        settings: Settings, or values by name (``{"eta": 1.5}``) on top of ``profile``.
        profile: A shipped profile's name (``barn``) or a TOML file.
        record: An MCAP file to record the run to; none if not given.
        start: Start pose (x [m], y [m], yaw [rad]); the world's ``start`` site if not given.
        goal: Goal (x, y) [m]; the world's ``goal`` site if not given.
        config: Control period and endings; the defaults if not given.
        observers: More observers of the run.

    Raises:
        InputError: A world, robot, method, setting or output that cannot be used.
    """
    from apf_mj.record.observers import run_observers

    case = scenario(world, robot, start, goal)
    controller = controller_for(case.robot, method, _settings(settings, profile))
    opened = run_observers(None if record is None else Path(record))
    return run(case, controller, config or RunConfig(), [*opened.observers, *observers])


def simulate_batch(
    worlds: Sequence[str | Path],
    robot: str | Path = "diffbot",
    method: str = "modified",
    *,
    settings: Sequence[Settings | Mapping[str, float] | None] | None = None,
    config: RunConfig | None = None,
    threads: int | None = None,
) -> list[Outcome]:
    """Run one field method (``classic`` or ``modified``) in many worlds, stepped together.

    Each run's outcome is the one :func:`simulate` gives it alone.

    Args:
        worlds: One world (name or file) per run; a world may repeat.
        robot: The one robot of every run.
        method: ``classic`` or ``modified``.
        settings: Per run, its settings (default: the defaults for all).
        config: Shared control period and endings.
        threads: Physics threads (default: the CPUs this process may use).
    """
    from apf_mj.sim.batch import run_batch

    cases = [scenario(w, robot) for w in worlds]
    chosen = settings if settings is not None else [None] * len(cases)
    controllers = [controller_for(c.robot, method, _settings(s, None))
                   for c, s in zip(cases, chosen, strict=True)]
    return run_batch(cases, controllers, config or RunConfig(), threads=threads)


def run_bench(
    suites: Sequence[str] = ("all",),
    methods: Sequence[str] = METHOD_NAMES,
    robot: str | Path = "diffbot",
    *,
    settings: Settings | Mapping[str, float] | None = None,
    profile: str | None = None,
    time_limit: float = 200.0,
    jobs: int = 1,
) -> list[RunRecord]:
    """Run and score every world of ``suites`` with every method, as ``apf-mj bench`` does.

    Returns:
        One record per run, in world then method order; ``to_dict()`` gives its plain values.
    """
    from apf_mj.bench import suite

    plan = suite.plan_suites(list(suites), robot_path(robot), list(methods),
                             _settings(settings, profile), RunConfig(time_limit=time_limit))
    return suite.run_jobs(plan.jobs, jobs, progress=False, costs=plan.costs)
