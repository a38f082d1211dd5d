"""The Python API in a few calls: one run, many runs batched, a bench.

>>> import apf_mj
>>> outcome = apf_mj.simulate(world="gnron", robot="jackal", method="escape")  # doctest: +SKIP
>>> outcome.status, outcome.path_length                                          # doctest: +SKIP

Worlds and robots are shipped names (``clutter``, ``diffbot``, ``jackal``) or files; settings
are the names ``--set`` takes on the command line (``eta``, ``rho0``, ...).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from apf_mj.bench.records import RunRecord
from apf_mj.errors import ParameterError
from apf_mj.model.resources import builtin_worlds, file_or_shipped, robot_path
from apf_mj.model.world import Pose2D, Scenario, load_scenario
from apf_mj.nav.methods import (
    METHOD_NAMES,
    Settings,
    check_method,
    check_once_each,
    controller_for,
    robot_settings,
)
from apf_mj.nav.params import check_count, fits_float
from apf_mj.outputs import names_a_folder
from apf_mj.sim.config import RunConfig
from apf_mj.sim.limits import check_run
from apf_mj.sim.loop import Observer, check_config, check_observers, run
from apf_mj.sim.outcome import Outcome


def _world(world: str | Path) -> Path:
    name = _path(world, "world", "a built-in world's name or a world file")
    return file_or_shipped(str(name), builtin_worlds(), "world file", "built-in world")


def _path(value: object, label: str, what: str = "a file path") -> Path:
    """``value`` (a str or path, not empty) as a path, or a ParameterError naming ``label``."""
    if not isinstance(value, (str, Path)) or not str(value).strip():
        raise ParameterError(f"{label} must be {what}, got {value!r}")
    return Path(value)


def _listed(value: object, label: str, what: str) -> list:
    """``value``, a sequence (or any iterable) of ``what``, as a list; one str or path as one.

    Raises:
        ParameterError: ``value`` is no iterable, naming ``label``.
    """
    if isinstance(value, (str, Path)):
        return [value]
    if not isinstance(value, Iterable) or isinstance(value, (bytes, Mapping, Settings)):
        raise ParameterError(f"{label} must be a sequence of {what}, not "
                             f"{type(value).__name__}")
    return list(value)


def _settings(settings: Settings | Mapping[str, float] | None, profile: str | None,
              label: str = "settings") -> Settings:
    from apf_mj.profiles import load_profile

    if profile is not None:
        _path(profile, "profile", "a shipped profile's name or a TOML file")
    if isinstance(settings, Settings):
        if profile is not None:  # it holds every value: the profile's would all be dropped
            raise ParameterError(f"{label}: a Settings holds every value, so profile "
                                 f"{profile!r} would do nothing; give the profile and a mapping "
                                 "of the names to set on top of it, or the Settings alone")
        return settings  # each group of its kind: Settings refuses one of another
    base = load_profile(str(profile)) if profile else Settings()
    if settings is not None and not isinstance(settings, Mapping):
        raise ParameterError(f"{label} must be Settings, a mapping of names to numbers or "
                             f"None, not {type(settings).__name__}")
    return base.with_values(dict(settings or {}), text=False)


def _is_method(name: str) -> bool:
    """Whether ``name`` is a method (:func:`~apf_mj.nav.methods.check_method`)."""
    try:
        check_method(name)
    except ParameterError:
        return False
    return True


def _numbers(value: object, count: int, label: str) -> tuple[float, ...]:
    """``value`` as ``count`` finite numbers, or a ParameterError naming ``label``."""
    given: tuple[object, ...] = tuple(value) if isinstance(value, Iterable) else ()
    # Not a str, a bool (NumPy's too: True is no coordinate) or None.
    if len(given) != count or not all(fits_float(v) and math.isfinite(v)  # type: ignore[arg-type]
                                      for v in given):
        raise ParameterError(f"{label} must be {count} finite numbers, got {value!r}")
    return tuple(float(v) for v in given)  # type: ignore[arg-type]


def scenario(world: str | Path = "clutter", robot: str | Path = "diffbot",
             start: Pose2D | tuple[float, float, float] | None = None,
             goal: tuple[float, float] | None = None) -> Scenario:
    """The compiled world with the robot at its start (a shipped name or a file for each).

    Raises:
        InputError: A world or robot that cannot be used, or a ``start`` that is not a
            :class:`~apf_mj.model.world.Pose2D` or three numbers, or a ``goal`` that is not two.
    """
    pose = start if start is None or isinstance(start, Pose2D) else \
        Pose2D(*_numbers(start, 3, "start"))
    point = None if goal is None else _numbers(goal, 2, "goal")
    robot = _path(robot, "robot", "a shipped robot's name or a robot file")
    return load_scenario(_world(world), robot_path(robot), start=pose,
                         goal=None if point is None else (point[0], point[1]))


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
        method: One of :data:`~apf_mj.nav.methods.METHOD_NAMES`, or a learned policy,
            ``policy:PATH.zip`` or ``policy:MODULE:FUNCTION`` (:mod:`apf_mj.nav.policy_spec`).
        settings: Settings (without ``profile``), or values by name, numbers
            (``{"eta": 1.5}``), on top of ``profile``.
        profile: A shipped profile's name (``barn``) or a TOML file.
        record: An MCAP file to record the run to; none if not given.
        start: Start pose (x [m], y [m], yaw [rad]); the world's ``start`` site if not given.
        goal: Goal (x, y) [m]; the world's ``goal`` site if not given.
        config: Control period and endings; the defaults if not given.
        observers: More observers of the run.

    Returns:
        How the run went, with the fields of ``apf-mj run --json``: the recording (None if
        none), the files, the settings, the start and the goal as well.

    Raises:
        InputError: A world, robot, method, setting or output that cannot be used.
    """
    from apf_mj.outputs import partial_path
    from apf_mj.record.observers import run_observers

    check_method(method)
    given = check_observers(observers)
    run_config = check_config(config)
    target = None if record is None else _path(record, "record")
    if target is not None and names_a_folder(str(record)):  # the Path would drop the slash
        raise ParameterError(f"record must be a file path, got {record!r}, a folder's path")
    if target is not None:
        from apf_mj.record.video import check_recording_name

        check_recording_name(target, "record")
    case = scenario(world, robot, start, goal)
    chosen = robot_settings(case.robot, _settings(settings, profile).for_world(bool(case.movers)))
    controller = controller_for(case.robot, method, chosen)
    check_run(case, controller)  # as the command line does: a map that fits the world
    opened = run_observers(target)
    try:
        outcome = run(case, controller, run_config, [*opened.observers, *given])
    except BaseException:
        opened.discard()  # a run that failed part way leaves no half-written recording
        raise
    # As ``apf-mj run --json`` says it: a recording that could not be finished is its partial.
    finished = opened.recording is not None and opened.failure is None
    return outcome.with_settings(
        chosen, opened.recording if finished else None,
        None if finished or opened.recording is None else partial_path(opened.recording))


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

    Each run's outcome is the one :func:`simulate` gives it alone. Runs that track movers
    (``track=1``, the default in a world with movers) keep a tracker each, so they are run one
    after the other instead, with the same outcomes.

    Args:
        worlds: One world (name or file) per run; a world may repeat.
        robot: The one robot of every run.
        method: ``classic`` or ``modified``.
        settings: Per run, its settings (default: the defaults for all).
        config: Shared control period and endings.
        threads: Physics threads (default: the CPUs this process may use).
    """
    from apf_mj.sim.batch import batchable, batchable_method, run_batch

    check_count(threads, "threads", none_ok=True)
    check_method(method)
    if not batchable_method(method):
        raise ParameterError(f"method {method!r} keeps state of its own per run and cannot "
                             "run batched; batched methods: classic, modified")
    run_config = check_config(config)
    cases = [scenario(w, robot) for w in _listed(worlds, "worlds", "world names or files")]
    if settings is not None:  # one per world: one mapping for all is no list of them
        if isinstance(settings, str):
            raise ParameterError(f"settings must be a sequence of settings, one per world, not "
                                 f"str {settings!r}")
        settings = _listed(settings, "settings", "settings, one per world")
    if settings is not None and len(settings) != len(cases):
        raise ParameterError(f"settings: {len(settings)} for {len(cases)} worlds; give one "
                             "per world, or none")
    chosen = [robot_settings(c.robot, _settings(s, None).for_world(bool(c.movers)))
              for c, s in zip(cases, settings if settings is not None else [None] * len(cases),
                              strict=True)]
    controllers = [controller_for(c.robot, method, s)
                   for c, s in zip(cases, chosen, strict=True)]
    if all(batchable(c) for c in controllers):
        outcomes = run_batch(cases, controllers, run_config, threads=threads)
    else:
        outcomes = [run(case, controller, run_config)
                    for case, controller in zip(cases, controllers, strict=True)]
    return [o.with_settings(s) for o, s in zip(outcomes, chosen, strict=True)]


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

    With ``jobs`` > 1 the runs go to worker processes, and each one imports the main script
    again: in a script, call this under the ``__main__`` guard, or it is refused at once::

        import apf_mj

        if __name__ == "__main__":
            records = apf_mj.run_bench(["basic"], jobs=2)

    Args:
        suites: Suites by name, folders of worlds or world files.
        methods: The methods to run in each world: names of
            :data:`~apf_mj.nav.methods.METHOD_NAMES`, or learned policies, ``policy:PATH.zip``
            (Stable-Baselines3) or ``policy:MODULE:FUNCTION`` (:mod:`apf_mj.nav.policy_spec`).
        robot: A shipped robot's name or a robot MJCF file.
        settings: Settings (without ``profile``), or values by name, numbers, on top of
            ``profile``.
        profile: A shipped profile's name or a TOML file.
        time_limit: Simulated-time limit of each run [s].
        jobs: Worker processes; 1 runs everything in this process.

    Returns:
        One record per run, in world then method order; ``to_dict()`` gives its plain values.

    Raises:
        InputError: A bad suite, method or setting, or ``jobs`` > 1 called from a script's
            top level outside ``if __name__ == "__main__":``.
    """
    from apf_mj.bench import suite
    from apf_mj.bench.guard import check_main_guard
    from apf_mj.nav.policy_spec import check_policies

    check_count(jobs, "jobs")
    if jobs > 1:
        check_main_guard(f"run_bench(jobs={jobs})")  # before any world is loaded

    # A string is one name: "modified" is no list of the methods m, o, d, ...
    suites = _listed(suites, "suites", "suite names, folders or world files")
    methods = _listed(methods, "methods", "method names")
    if not suites:
        raise ParameterError("suites: none given; name a suite (such as 'all'), a folder of "
                             "worlds or a world file")
    suites = [str(_path(name, "a suite", "a suite's name, a folder of worlds or a world file"))
              for name in suites]  # a folder given as a Path as well as by its name
    unknown = [m for m in methods if not isinstance(m, str) or not _is_method(m)]
    if unknown or not methods:
        said = f"unknown {', '.join(map(repr, unknown))}" if unknown else "none given"
        raise ParameterError(f"methods: {said}; known: {', '.join(METHOD_NAMES)}, "
                             "policy:PATH.zip, policy:MODULE:FUNCTION")
    check_once_each(methods)
    check_policies(methods)  # one that does not load: refused, not an error record per run
    robot = _path(robot, "robot", "a shipped robot's name or a robot file")
    plan = suite.plan_suites(suites, robot_path(robot), methods,
                             _settings(settings, profile), RunConfig(time_limit=time_limit))
    return suite.run_plan(plan, jobs, progress=False)
