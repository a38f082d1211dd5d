"""``apf-mj bench``: every world x method, in parallel over processes, scored and reported.

Each run is scored against the known world (see :mod:`apf_mj.bench.scoring`): outcome, sim time,
controller iterations, path length, its ratio to the shortest collision-free path, minimum
clearance, and two oscillation measures. Results go to a CSV, a JSON and a Markdown report,
with a picture per world when matplotlib is installed (the ``plot`` extra).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import statistics
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar, overload

import numpy as np

from apf_mj.bench.records import RunRecord
from apf_mj.bench.scoring import (
    diagnose,
    heading_change_per_metre,
    score_ratio,
    yaw_rate_reversals,
)
from apf_mj.errors import ApfMjError, InputError, ModelError
from apf_mj.model.floorplan import shortest_path
from apf_mj.model.resources import builtin_worlds, suite_names, suite_worlds
from apf_mj.model.world import Pose2D, Scenario, load_scenario
from apf_mj.nav.controller import Controller
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.sim.limits import check_run
from apf_mj.sim.loop import Outcome, RunConfig, StepInfo, run

TRAIL_STEP = 0.1
"""Spacing of the trajectory points kept for pictures [m]."""

RUN_FIELDS = [
    "world", "method", "status", "reached", "sim_time", "iterations", "path_length",
    "shortest_path", "path_ratio", "min_clearance", "final_distance",
    "heading_change_per_m", "yaw_reversals", "escapes", "diagnosis", "detail", "wall_time",
]
"""Columns of ``runs.csv``, in order."""


@dataclass(frozen=True)
class Job:
    """One run of a bench: a world with a method and its settings (picklable).

    Attributes:
        world: World file.
        robot: Robot file.
        method: Method name.
        overrides: Setting values by name (profile and ``--set``).
        config: Run settings.
        label: Name of the world in reports.
        optimal_time: BARN's optimal time for the world [s]; when set, the record gets the
            benchmark's success and score.
        start: Start pose; the world's ``start`` site if not given.
        record: MCAP file to record the run to; none if not given.
    """

    world: Path
    robot: Path
    method: str
    overrides: tuple[tuple[str, float], ...] = ()
    config: RunConfig = field(default_factory=RunConfig)
    label: str = ""
    optimal_time: float | None = None
    start: Pose2D | None = None
    record: Path | None = None


class _Trajectory:
    """Keeps what scoring needs from every update."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self.positions: list[np.ndarray] = []
        self.yaws: list[float] = []
        self.yaw_rates: list[float] = []
        self.modes: list[str] = []

    def on_start(self, *args: object) -> None:
        pass

    def on_step(self, info: StepInfo) -> None:
        self.times.append(info.time)
        self.positions.append(info.position)
        self.yaws.append(info.yaw)
        self.yaw_rates.append(info.command.twist.omega)
        self.modes.append(info.command.mode)

    def on_end(self, outcome: object) -> None:
        pass

    def trail(self) -> list[list[float]]:
        kept: list[list[float]] = []
        for p in self.positions:
            if not kept or math.hypot(p[0] - kept[-1][0], p[1] - kept[-1][1]) >= TRAIL_STEP:
                kept.append([round(float(p[0]), 3), round(float(p[1]), 3)])
        if self.positions:
            last = self.positions[-1]
            kept.append([round(float(last[0]), 3), round(float(last[1]), 3)])
        return kept


def _prepare(job: Job) -> tuple[Scenario, Controller, _Trajectory, list]:
    """The scenario, controller, trajectory keeper and observers of one job."""
    scenario = load_scenario(job.world, job.robot, start=job.start)
    settings = Settings().with_values(dict(job.overrides))
    controller = controller_for(scenario.robot, job.method, settings)
    check_run(scenario, controller)
    trajectory = _Trajectory()
    observers: list = [trajectory]
    if job.record is not None:
        from apf_mj.record.observers import run_observers

        # A rerun (a resumed sweep) replaces what an unfinished run of the same job left.
        observers += run_observers(job.record, overwrite=True).observers
    return scenario, controller, trajectory, observers


def _record(job: Job, scenario: Scenario, outcome: Outcome, trajectory: _Trajectory
            ) -> RunRecord:
    """A job's record: its outcome, scored against the known world."""
    robot = scenario.robot
    shortest = shortest_path(scenario, robot.half_width)
    barn: dict[str, object] = {}
    if job.optimal_time is not None:
        from apf_mj.bench.barn import clock_start, score

        # The challenge times a run from when the robot has moved 0.1 m.
        moved = clock_start(np.array(trajectory.times), np.array(trajectory.positions),
                            scenario.start.xy)
        barn = dict(barn=True, optimal_time=job.optimal_time, barn_time=outcome.sim_time - moved,
                    score=score(outcome.reached, outcome.sim_time - moved, job.optimal_time))
    return RunRecord(
        status=outcome.status, reached=outcome.reached, sim_time=outcome.sim_time,
        iterations=outcome.iterations, path_length=outcome.path_length,
        min_clearance=outcome.min_clearance, final_distance=outcome.final_distance,
        wall_time=outcome.wall_time, realtime_factor=outcome.realtime_factor,
        world=job.label or scenario.name, method=outcome.method,
        perception=outcome.perception, detail=outcome.detail,
        shortest_path=shortest if math.isfinite(shortest) else None,
        path_ratio=score_ratio(outcome.path_length, shortest, job.config.goal_tolerance)
        if outcome.reached else None,
        heading_change_per_m=heading_change_per_metre(np.array(trajectory.yaws),
                                                      outcome.path_length),
        yaw_reversals=yaw_rate_reversals(np.array(trajectory.yaw_rates)),
        diagnosis="" if outcome.reached else (
            "collision" if outcome.status == "collision" else
            diagnose(np.array(trajectory.times), np.array(trajectory.positions),
                     np.array(trajectory.yaw_rates))),
        escapes=sum(1 for a, b in zip(trajectory.modes, trajectory.modes[1:], strict=False)
                    if a != b and b == "escape"),
        trail=trajectory.trail(),
        start=[scenario.start.x, scenario.start.y, scenario.start.yaw],
        goal=scenario.goal.tolist(),
        world_file=str(job.world),
        **barn,  # type: ignore[arg-type]
    )


def error_record(job: Job, exc: BaseException) -> RunRecord:
    """The record of a job that failed: status ``error``, the reason in ``detail``."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    if not isinstance(exc, ApfMjError):
        text = f"{type(exc).__name__}: {text}"
    barn = job.optimal_time is not None
    return RunRecord(
        status="error", reached=False, sim_time=0.0, iterations=0, path_length=0.0,
        min_clearance=None, final_distance=None, wall_time=0.0, realtime_factor=None,
        world=job.label or Path(job.world).stem, method=job.method,
        perception=job.config.perception, detail=text, diagnosis="error",
        world_file=str(job.world), barn=barn, optimal_time=job.optimal_time,
        score=0.0 if barn else None)


def run_job(job: Job) -> RunRecord:
    """Run and score one job; the record has the :data:`RUN_FIELDS` and a ``trail``.

    A job that fails (a world that does not load, settings the world cannot take, a fault
    during the run) gives an :func:`error_record`, so the other jobs go on.
    """
    try:
        scenario, controller, trajectory, observers = _prepare(job)
        outcome = run(scenario, controller, job.config, observers)
        return _record(job, scenario, outcome, trajectory)
    except (Exception, MemoryError) as exc:  # one run's failure must not end the bench
        return error_record(job, exc)


def run_job_batch(jobs: Sequence[Job], threads: int = 1) -> list[RunRecord]:
    """Run jobs together as one batch (:mod:`apf_mj.sim.batch`): the records :func:`run_job` gives.

    Jobs that cannot share a batch (an ``escape`` controller, different robots or run
    settings) run one by one instead.

    Args:
        jobs: What to run.
        threads: Physics threads of the batch; 1 where processes already use the cores.
    """
    from apf_mj.sim.batch import batchable, run_batch

    try:
        prepared = [_prepare(job) for job in jobs]
    except (Exception, MemoryError):
        return [run_job(job) for job in jobs]  # each failing job gets its error record
    if len(jobs) < 2 or len({(j.robot, j.config) for j in jobs}) > 1 or \
            len({p[1].method for p in prepared}) > 1 or not all(batchable(p[1])
                                                               for p in prepared):
        return [run_job(job) for job in jobs]
    outcomes = run_batch([p[0] for p in prepared], [p[1] for p in prepared], jobs[0].config,
                         [p[3] for p in prepared], threads=threads)
    return [_record(job, p[0], outcome, p[2])
            for job, p, outcome in zip(jobs, prepared, outcomes, strict=True)]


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
                                 "a folder of worlds or a world file")
        for world in worlds:
            if world.resolve() not in {w.resolve() for w in found}:
                found.append(world)
    return found


_J = TypeVar("_J")
_R = TypeVar("_R", RunRecord, dict, list[dict])


@overload
def run_jobs(jobs: Sequence[Job], workers: int, progress: bool,
             runner: Callable[[Job], RunRecord] = ...,
             on_result: Callable[[int, RunRecord], None] | None = ...,
             total: int | None = ..., costs: Sequence[float] | None = ...
             ) -> list[RunRecord]: ...


@overload
def run_jobs(jobs: Sequence[_J], workers: int, progress: bool, runner: Callable[[_J], _R],
             on_result: Callable[[int, _R], None] | None = ...,
             total: int | None = ..., costs: Sequence[float] | None = ...) -> list[_R]: ...


def run_jobs(jobs: Sequence[Any], workers: int, progress: bool,
             runner: Callable[[Any], RunRecord | dict | list[dict]] = run_job,
             on_result: Callable[[int, Any], None] | None = None,
             total: int | None = None, costs: Sequence[float] | None = None) -> list[Any]:
    """Run ``jobs`` over ``workers`` processes (in this one if 1), in the order given back.

    Args:
        jobs: What to run.
        workers: Processes to use.
        progress: Whether to show a progress bar on stderr.
        runner: The function that runs one job (module-level, so it can be pickled); it may
            return a list of records for a job that is several runs.
        on_result: Told each job's index and result as soon as it is done.
        total: Runs in all, for the progress bar (default: one per job).
        costs: An estimate of each job's cost; the pool takes the costliest first, so the last
            jobs to finish are short ones and no worker idles long at the end.
    """
    bar = progress_bar(total or len(jobs)) if progress else None
    results: list[RunRecord | dict | list[dict] | None] = [None] * len(jobs)
    workers = max(1, min(workers, len(jobs)))
    try:
        if workers <= 1:
            for i, job in enumerate(jobs):
                result = runner(job)
                _raise_if_interrupted(result)
                results[i] = result
                if on_result is not None:
                    on_result(i, results[i])
                tick(bar, results[i])
        else:
            context = multiprocessing.get_context("spawn")
            order = range(len(jobs)) if costs is None else sorted(
                range(len(jobs)), key=lambda i: -costs[i])
            with ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                     initializer=watch_parent, initargs=(os.getpid(),)) as pool:
                try:
                    futures = {pool.submit(runner, jobs[i]): i for i in order}
                    for future in as_completed(futures):
                        i = futures[future]
                        results[i] = future.result()
                        if on_result is not None:
                            on_result(i, results[i])
                        tick(bar, results[i])
                except BaseException:
                    # Interrupted: start nothing more, and end the runs under way now.
                    workers_now = list((getattr(pool, "_processes", None) or {}).values())
                    pool.shutdown(wait=False, cancel_futures=True)
                    end_workers(workers_now)
                    raise
    finally:
        if bar is not None:
            bar.close()
    return [r for r in results if r is not None]


def _raise_if_interrupted(result: RunRecord | dict | list[dict]) -> None:
    """A run that a signal ended (in this process) ends the whole set of runs."""
    for record in result if isinstance(result, list) else [result]:
        values = record.to_dict() if isinstance(record, RunRecord) else record
        if values.get("status") == "interrupted":
            raise KeyboardInterrupt(values.get("detail") or "SIGINT")


PARENT_POLL = 0.5
"""How often a worker checks that the process that started it is alive [s]."""


def watch_parent(parent: int) -> None:
    """In a worker: exit as soon as ``parent`` is gone (killed outright, say), never linger.

    On Linux the kernel sends the worker SIGKILL when its parent dies; elsewhere, and as a
    second line, a daemon thread polls the parent's id.
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:
        os._exit(1)

    def poll() -> None:
        while True:
            time.sleep(PARENT_POLL)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=poll, name="apf-mj-parent-watch", daemon=True).start()


def end_workers(processes: Sequence[multiprocessing.Process]) -> None:
    """Terminate a pool's worker processes and wait for them (an interrupt or a signal)."""
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)
        if process.is_alive():
            process.kill()


def progress_bar(total: int):
    """A progress bar on stderr for ``total`` runs."""
    from tqdm import tqdm

    return tqdm(total=total, unit="run", file=sys.stderr, dynamic_ncols=True)


def tick(bar, record: RunRecord | dict | list[dict] | None) -> None:
    """Advance ``bar`` (if any) by one finished run, or by each of a list of runs."""
    if bar is None or record is None:
        return
    for one in record if isinstance(record, list) else [record]:
        values = one.to_dict() if isinstance(one, RunRecord) else one
        bar.set_postfix_str(f"{values['world']} {values['method']}: {values['status']}",
                            refresh=False)
        bar.update(1)


def summarise(records: Iterable[dict], methods: Sequence[str]) -> dict[str, dict]:
    """Per method: runs, success rate, collisions, and mean/median figures of its successes."""
    figures = ("sim_time", "iterations", "path_length", "path_ratio", "min_clearance",
               "heading_change_per_m", "yaw_reversals")
    summary: dict[str, dict] = {}
    records = list(records)
    for method in methods:
        mine = [r for r in records if r["method"] == method]
        good = [r for r in mine if r["reached"]]
        entry: dict[str, object] = {
            "runs": len(mine),
            "reached": len(good),
            "success_rate": len(good) / len(mine) if mine else None,
            "collisions": sum(r["status"] == "collision" for r in mine),
            "stuck": sum(r["status"] == "stuck" for r in mine),
            "timeouts": sum(r["status"] == "timeout" for r in mine),
            "errors": sum(r["status"] == "error" for r in mine),
        }
        for name in figures:
            values = [r[name] for r in good if r.get(name) is not None]
            entry[f"mean_{name}"] = statistics.fmean(values) if values else None
            entry[f"median_{name}"] = statistics.median(values) if values else None
        summary[method] = entry
    return summary


@dataclass(frozen=True)
class BenchPlan:
    """The jobs of one bench, with what its report says of them.

    Attributes:
        jobs: Every run, world by world, method by method.
        methods: The methods, in the order of the report.
        title: What was benched, for the report.
        costs: An estimate of each job's cost (for the pool's order), or None.
        barn: Whether the BARN protocol applies (scores, the BARN summary, picked pictures).
    """

    jobs: tuple[Job, ...]
    methods: tuple[str, ...]
    title: str
    costs: tuple[float, ...] | None = None
    barn: bool = False


def plan_suites(suites: Sequence[str], robot: Path, methods: Sequence[str],
                settings: Settings, config: RunConfig) -> BenchPlan:
    """Every world of ``suites`` with every method; every world loads before any run starts.

    Raises:
        InputError: A suite is unknown or a world does not load.
    """
    worlds = resolve_suites(suites)
    loaded, broken, failing = {}, [], 0
    for world in worlds:
        try:
            loaded[world] = load_scenario(world, robot)
        except ModelError as exc:
            failing += 1
            if str(exc) not in broken:  # a bad robot fails every world the same way
                broken.append(str(exc))
    if broken:
        raise ModelError(f"{failing} of the {len(worlds)} worlds do not load: "
                         + "; ".join(broken))
    values = tuple(settings.values().items())
    jobs = tuple(Job(world, robot, method, values, config)
                 for world in worlds for method in methods)
    costs = tuple(job_cost(loaded[job.world], job.method) for job in jobs)
    return BenchPlan(jobs, tuple(methods), ", ".join(suites), costs)


def plan_barn(folder: Path, selection: Sequence[int] | None, converted: Path, robot: Path,
              methods: Sequence[str], settings: Settings, sense_every_step: bool = False,
              warn: Callable[[str], None] | None = None) -> BenchPlan:
    """The BARN worlds in ``folder`` under the challenge's protocol, converted into ``converted``.

    Args:
        folder: The BARN ``worlds`` folder (``world_N.world`` and the path files).
        selection: World indices to run; all if None.
        converted: A folder to create for the MJCF worlds.
        robot: Robot file.
        methods: Methods to run.
        settings: Controller settings.
        sense_every_step: As :class:`~apf_mj.sim.loop.RunConfig`.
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
    load_scenario(files[0][1], robot)  # the robot loads, before any run starts
    values = tuple(settings.values().items())
    jobs = tuple(Job(path, robot, method, values, config, f"world_{i}", times[i])
                 for i, path in files for method in methods)
    return BenchPlan(jobs, tuple(methods), f"BARN {folder}", barn=True)


def write_outputs(out: Path, plan: BenchPlan, runs: Sequence[RunRecord], meta: dict,
                  plots_wanted: bool = True) -> dict[str, dict]:
    """Write runs.csv, runs.json, report.md and (with the plot extra) pictures into ``out``.

    Returns:
        The summary per method (:func:`summarise`).
    """
    records = [run.to_dict() for run in runs]
    from apf_mj.bench import plots, report

    methods = list(plan.methods)
    summary = summarise(records, methods)
    if plan.barn:
        meta["barn"] = report.barn_summary(records, methods)
    pictures: dict[str, str] = {}
    if plots_wanted and plots.available():
        plots.plot_summary(summary, methods, out / "summary.png", plan.title)
        pictures["summary"] = "summary.png"
        shown = report.barn_picks(records) if plan.barn else None
        robot = plan.jobs[0].robot
        for world in dict.fromkeys(job.world for job in plan.jobs):
            mine = [r for r in records if r["world_file"] == str(world)]
            if not mine or (shown is not None and mine[0]["world"] not in shown):
                continue
            label = mine[0]["world"]
            name = f"{label}.png" if label.startswith("world_") else f"world_{label}.png"
            plots.plot_world(load_scenario(world, robot), mine, out / name, label)
            pictures[label] = name
    fields = RUN_FIELDS + (["optimal_time", "barn_time", "score"] if plan.barn else [])
    report.write_tables(out, records, summary, meta, fields)
    (out / "report.md").write_text(report.markdown(records, summary, meta, methods, pictures))
    return summary
