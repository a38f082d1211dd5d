"""``apf-mj bench``'s plan: every world of some suites (or the BARN worlds) x every method.

Each run is a :class:`~apf_mj.bench.jobs.Job`; :func:`~apf_mj.bench.pool.run_jobs` runs them
in parallel over processes and :mod:`apf_mj.bench.outputs` writes what they gave.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from apf_mj.bench.barn import Selection
from apf_mj.bench.jobs import Job
from apf_mj.bench.pool import run_jobs as run_jobs  # apf_mj.api runs a plan by this name
from apf_mj.bench.records import RunRecord
from apf_mj.errors import InputError, ModelError, did_you_mean
from apf_mj.model.resources import builtin_worlds, suite_names, suite_worlds
from apf_mj.model.world import Scenario, load_scenario
from apf_mj.nav.methods import Settings, robot_settings
from apf_mj.sim.config import RunConfig


def job_cost(scenario: Scenario, method: str) -> float:
    """A rough estimate of a job's cost, for ordering: its straight-line way [m], escape x2."""
    distance = float(np.linalg.norm(scenario.goal - scenario.start.xy))
    return distance * (2.0 if method == "escape" else 1.0)


def resolve_suites(names: Sequence[str]) -> list[Path]:
    """World files of suite names, folders of worlds, or world files; duplicates dropped.

    Raises:
        InputError: A name is neither a suite, a folder with worlds, nor a world file.
    """
    found: list[Path] = []
    for name in names:
        worlds = suite_worlds(name)
        path = Path(name)
        if worlds is None:
            if path.is_dir():
                worlds = sorted(p for p in path.iterdir()
                                if p.suffix.lower() == ".xml" and p.is_file())
                if not worlds:
                    raise InputError(f"{name}: folder has no .xml worlds")
            elif path.is_file():
                worlds = [path]
            elif name in builtin_worlds():
                worlds = [builtin_worlds()[name]]
            else:
                raise InputError(f"{name}: not a suite ({', '.join(suite_names())}), "
                                 "a folder of worlds or a world file"
                                 f"{did_you_mean(name, [*suite_names(), *builtin_worlds()])}")
        for world in worlds:
            if world.resolve() not in {w.resolve() for w in found}:
                found.append(world)
    return found


@dataclass(frozen=True)
class BenchPlan:
    """The jobs of one bench, with what its report says of them.

    Attributes:
        jobs: Every run, world by world, method by method.
        methods: The methods, in the order of the report.
        title: What was benched, for the report.
        costs: An estimate of each job's cost (for the pool's order), or None.
        barn: Whether the BARN protocol applies (scores, the BARN summary, picked pictures).
        fleet: Whether some worlds hold several robots: their jobs give one record per
            robot (:func:`~apf_mj.bench.jobs.run_fleet_job`).
        settings: Every setting by name as the bench's robot runs with it
            (:func:`~apf_mj.nav.methods.robot_settings`: its file's in their place), for the
            report; the run's own where no world holds the robot alone.
    """

    jobs: tuple[Job, ...]
    methods: tuple[str, ...]
    title: str
    costs: tuple[float, ...] | None = None
    barn: bool = False
    fleet: bool = False
    settings: dict[str, float] = field(default_factory=dict)


def plan_suites(suites: Sequence[str], robot: Path, methods: Sequence[str],
                settings: Settings, config: RunConfig) -> BenchPlan:
    """Every world of ``suites`` with every method; every world loads before any run starts.

    Each run takes ``settings`` for its world (:meth:`~apf_mj.nav.methods.Settings.for_world`:
    it tracks movers where the world has them or several robots, unless ``track`` is set).

    Raises:
        InputError: A suite is unknown or a world does not load.
    """
    from apf_mj.model.fleet import is_fleet_world, load_fleet

    worlds = resolve_suites(suites)
    loaded, broken, failing = {}, [], 0
    fleets: dict[Path, float] = {}
    for world in worlds:
        try:
            if is_fleet_world(world):
                fleets[world] = sum(job_cost(m.scenario, "")
                                    for m in load_fleet(world, robot).members)
            else:
                loaded[world] = load_scenario(world, robot)
        except ModelError as exc:
            failing += 1
            if str(exc) not in broken:  # a bad robot fails every world the same way
                broken.append(str(exc))
    if broken:
        raise ModelError(f"{failing} of the {len(worlds)} worlds do not load: "
                         + "; ".join(broken))
    values = tuple(settings.overrides().items())
    jobs = tuple(Job(world, robot, method, values, config, fleet=world in fleets)
                 for world in worlds for method in methods)
    costs = tuple(fleets[job.world] * (2.0 if job.method == "escape" else 1.0)
                  if job.fleet else job_cost(loaded[job.world], job.method) for job in jobs)
    ran_with = robot_settings(next(iter(loaded.values())).robot, settings) if loaded else settings
    return BenchPlan(jobs, tuple(methods), ", ".join(suites), costs, fleet=bool(fleets),
                     settings=ran_with.values())


def flatten(results: Sequence[RunRecord | list[RunRecord]]) -> list[RunRecord]:
    """The records of jobs, a multi-robot job's (a list, one per robot) in line."""
    return [r for result in results for r in (result if isinstance(result, list) else [result])]


def run_plan(plan: BenchPlan, workers: int, progress: bool,
             on_result: Callable[[int, RunRecord | list[RunRecord]], None] | None = None
             ) -> list[RunRecord]:
    """Run every job of ``plan`` (:func:`run_jobs`); one record per run, per robot.

    A plan with multi-robot worlds (:attr:`BenchPlan.fleet`) runs each of their jobs with
    :func:`~apf_mj.bench.jobs.run_fleet_job`, whose records, one per robot, come in line.
    """
    from apf_mj.bench.jobs import run_bench_job, run_job

    runner = run_bench_job if plan.fleet else run_job
    return flatten(run_jobs(plan.jobs, workers, progress, runner=runner,  # type: ignore[arg-type]
                            on_result=on_result, costs=plan.costs))


def plan_barn(folder: Path, selection: Sequence[int] | Selection | None, converted: Path,
              robot: Path, methods: Sequence[str], settings: Settings,
              sense_every_step: bool = False,
              warn: Callable[[str], None] | None = None) -> BenchPlan:
    """The BARN worlds in ``folder`` under the challenge's protocol, converted into ``converted``.

    Args:
        folder: The BARN ``worlds`` folder (``world_N.world`` and the path files).
        selection: World indices to run; all if None. Those of a range that have no
            world are skipped (:func:`~apf_mj.bench.barn.select_worlds`).
        converted: A folder to create for the MJCF worlds.
        robot: Robot file.
        methods: Methods to run.
        settings: Controller settings.
        sense_every_step: As :class:`~apf_mj.sim.config.RunConfig`.
        warn: Told of SDF elements that were left out.

    Raises:
        InputError: The folder or a world is missing or bad.
    """
    from apf_mj.bench import barn as protocol
    from apf_mj.model.sdf import convert

    worlds = protocol.find_worlds(folder, selection)
    times = {i: protocol.load_optimal_time(folder, i) for i, _ in worlds}
    converted.mkdir()
    files = []
    for index, source in worlds:
        target = converted / f"world_{index}.xml"
        conversion = convert(source, target, protocol.START, protocol.GOAL)
        if conversion.skipped and warn is not None:
            warn(f"{source}: left out {len(conversion.skipped)} element(s), e.g. "
                 f"{conversion.skipped[0]}")
        files.append((index, target))
    config = RunConfig(time_limit=protocol.TIME_LIMIT, goal_tolerance=protocol.SUCCESS_RADIUS,
                       stuck_window=2 * protocol.TIME_LIMIT, sense_every_step=sense_every_step)
    first = load_scenario(files[0][1], robot)  # the robot loads, before any run starts
    values = tuple(settings.overrides().items())
    jobs = tuple(Job(path, robot, method, values, config, f"world_{i}", times[i])
                 for i, path in files for method in methods)
    return BenchPlan(jobs, tuple(methods), f"BARN {folder}", barn=True,
                     settings=robot_settings(first.robot, settings).values())
