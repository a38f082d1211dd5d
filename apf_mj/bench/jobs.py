"""One run of a bench or sweep: what it runs, running it, and its record.

A :class:`Job` is a world with a method and its settings. :func:`run_job` runs it and scores
the outcome against the known world (see :mod:`apf_mj.bench.scoring`): outcome, sim time,
controller iterations, path length, its ratio to the shortest collision-free path, minimum
clearance, and two oscillation measures; :func:`run_job_batch` runs several as one batch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from apf_mj.bench.records import RunRecord
from apf_mj.bench.scoring import (
    diagnose,
    heading_change_per_metre,
    score_ratio,
    yaw_rate_reversals,
)
from apf_mj.errors import ApfMjError
from apf_mj.model.floorplan import shortest_path
from apf_mj.model.world import Pose2D, Scenario, load_scenario
from apf_mj.nav.controller import Controller
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.sim.config import RunConfig
from apf_mj.sim.limits import check_run
from apf_mj.sim.loop import StepInfo, run
from apf_mj.sim.outcome import Outcome

TRAIL_STEP = 0.1
"""Spacing of the trajectory points kept for pictures [m]."""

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
        fleet: Whether the world holds several robots (:func:`run_fleet_job` runs it).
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
    fleet: bool = False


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
    settings = Settings().with_values(dict(job.overrides)).for_world(bool(scenario.movers))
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
        at_fault=outcome.at_fault, min_mover_distance=outcome.min_mover_distance,
        min_person_distance=outcome.min_person_distance,
        time_near_person=outcome.time_near_person,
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
    """Run and score one job; the record has the ``runs.csv`` fields and a ``trail``.

    The fields are :data:`~apf_mj.bench.outputs.RUN_FIELDS`. A job that fails (a world that does
    not load, settings the world cannot take, a fault during the run) gives an
    :func:`error_record`, so the other jobs go on.
    """
    try:
        scenario, controller, trajectory, observers = _prepare(job)
        outcome = run(scenario, controller, job.config, observers)
        return _record(job, scenario, outcome, trajectory)
    except (Exception, MemoryError) as exc:  # one run's failure must not end the bench
        return error_record(job, exc)


def run_fleet_job(job: Job) -> list[RunRecord]:
    """Run and score a job on a multi-robot world: one record per robot.

    Each robot's record is a single run's (:func:`run_job`), its world named
    ``<world>/<robot>``; a robot whose entry names no method takes the job's. A job that
    fails gives one :func:`error_record`.
    """
    from apf_mj.model.fleet import load_fleet
    from apf_mj.sim.fleet import run_fleet

    try:
        fleet = load_fleet(job.world, job.robot)
        settings = Settings().with_values(dict(job.overrides)).for_world(True)
        controllers = []
        for member in fleet.members:
            controller = controller_for(member.scenario.robot,
                                        member.entry.method or job.method, settings)
            check_run(member.scenario, controller)
            controllers.append(controller)
        trajectories = [_Trajectory() for _ in fleet.members]
        result = run_fleet(fleet, controllers, job.config, [[t] for t in trajectories])
        return [_record(replace(job, label=f"{job.label or fleet.name}/{member.name}"),
                        member.scenario, outcome, trajectory)
                for member, outcome, trajectory in zip(fleet.members, result.outcomes,
                                                       trajectories, strict=True)]
    except (Exception, MemoryError) as exc:  # one run's failure must not end the bench
        return [error_record(job, exc)]


def run_bench_job(job: Job) -> RunRecord | list[RunRecord]:
    """:func:`run_fleet_job` for a multi-robot world, else :func:`run_job`."""
    return run_fleet_job(job) if job.fleet else run_job(job)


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

