"""``apf-mj perf``: how close a headless run comes to the cost of its physics.

Six cases on the same compiled world and robot, each run several times, median kept:

1. ``floor``: ``mj_step`` with sensors disabled except in the last step of each control period
   (one ray evaluation per controller update) and constant wheel commands: the least work that
   gives the controller its readings.
2. ``naive``: ``mj_step`` with every sensor at every step, no controller.
3. ``trajectory``: the floor of the run's own path: the wheel commands of one full run
   replayed, the rays read once per update. Driving among obstacles costs more physics
   (contacts, collision pairs) than the floor's circle in the open.
4. ``full``: the closed loop (perception, field, drive, scoring), no recording.
5. ``full_recording``: the closed loop recording to MCAP, as a run does by default: the
   messages built and written by a recording process (:mod:`apf_mj.record.background`).
6. ``full_recording_inline``: the same, the messages built and written in the run's process
   (as with a live view).

A benchmark, not a test: its numbers depend on the machine.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from apf_mj.bench.perf_parts import _breakdown, _lasting, _recording_breakdown
from apf_mj.model.world import Scenario
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run
from apf_mj.sim.outcome import Outcome
from apf_mj.sim.stepping import step_period


@dataclass(frozen=True)
class CaseResult:
    """One case's median over its repeats.

    Attributes:
        seconds: Wall time [s].
        steps: Physics steps taken.
        sim_time: Simulated time [s].
        cpu_seconds: CPU time of the run's own process [s]: what other processes on a shared
            machine take from it is left out, and so is a recording process's work.
    """

    seconds: float
    steps: int
    sim_time: float
    cpu_seconds: float = 0.0

    @property
    def steps_per_second(self) -> float:
        """Physics steps per wall second."""
        return self.steps / self.seconds

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second."""
        return self.sim_time / self.seconds

    def to_dict(self) -> dict[str, float]:
        """JSON-ready figures."""
        return {"wall_time": self.seconds, "steps": self.steps, "sim_time": self.sim_time,
                "steps_per_second": self.steps_per_second,
                "realtime_factor": self.realtime_factor, "cpu_time": self.cpu_seconds}


def _physics(scenario: Scenario, duration: float, config: RunConfig, every: bool) -> CaseResult:
    model = scenario.model
    data = scenario.make_data()
    nstep = config.steps_per_update(model.opt.timestep)
    updates = round(duration / (nstep * model.opt.timestep))
    robot = scenario.robot
    data.ctrl[list(robot.actuators)] = 0.5 * robot.drive.max_wheel_speed, \
        0.4 * robot.drive.max_wheel_speed
    started, cpu = time.perf_counter(), time.process_time()
    for _ in range(updates):
        step_period(model, data, nstep, every)
    seconds = time.perf_counter() - started
    return CaseResult(seconds, updates * nstep, float(data.time), time.process_time() - cpu)


class _Commands:
    """An observer that keeps the wheel commands of every update, as the actuators got them."""

    def __init__(self) -> None:
        self.commands: list[np.ndarray] = []

    def on_start(self, scenario: Scenario, controller: object, config: RunConfig) -> None:
        self.commands.clear()

    def on_step(self, info: Any) -> None:
        self.commands.append(np.array(info.data.ctrl))

    def on_end(self, outcome: Outcome) -> None:
        pass


def _commands(scenario: Scenario, duration: float, config: RunConfig, method: str,
              settings: Settings) -> tuple[np.ndarray, int]:
    """The actuator commands of every update of one full run (updates, nu); its steps."""
    kept = _Commands()
    outcome = run(scenario, controller_for(scenario.robot, method, settings),
                  _lasting(config, duration), [kept])
    return np.array(kept.commands), round(outcome.sim_time / scenario.model.opt.timestep)


def _trajectory(scenario: Scenario, commands: np.ndarray, steps: int, config: RunConfig
                ) -> CaseResult:
    """The physics of a run's own path: its commands replayed, the rays read once per update.

    MuJoCo is deterministic, so the robot drives the same path as in the run, and this is what
    that path's physics costs, contacts near obstacles included: the floor of that very run.
    """
    model = scenario.model
    data = scenario.make_data()
    nstep = config.steps_per_update(model.opt.timestep)
    left = steps
    started, cpu = time.perf_counter(), time.process_time()
    for command in commands:  # the run's periods; its last may be short, at the time limit
        if left <= 0:
            break
        data.ctrl[:] = command
        step_period(model, data, min(nstep, left))
        left -= nstep
    seconds = time.perf_counter() - started
    return CaseResult(seconds, steps - max(left, 0), float(data.time),
                      time.process_time() - cpu)


def _loop(scenario: Scenario, duration: float, config: RunConfig, method: str,
          settings: Settings, record: Path | None, background: bool = True) -> CaseResult:
    robot = scenario.robot
    controller = controller_for(robot, method, settings)
    from apf_mj.record.observers import run_observers

    observers = run_observers(record, background=background).observers
    started, cpu = time.perf_counter(), time.process_time()
    outcome = run(scenario, controller, _lasting(config, duration), observers)
    seconds = time.perf_counter() - started
    steps = round(outcome.sim_time / scenario.model.opt.timestep)
    return CaseResult(seconds, steps, outcome.sim_time, time.process_time() - cpu)


def _ratio(cases: dict[str, list[CaseResult]], case: str, base: str, cpu: bool = False
           ) -> float:
    """The median over the repeats of ``case``'s speed over ``base``'s in the same repeat.

    The cases of a repeat run one after the other, so a machine whose speed drifts (a shared
    virtual machine) moves both alike; a ratio of medians would pair different moments.

    With ``cpu``, the speeds are steps per CPU second of the run's own process: on a shared
    machine, other processes slow every case's wall clock, unevenly; the process's own CPU
    time is what its code costs. A recording process's CPU is not counted: it runs beside the
    run, on another core when there is one.
    """
    def speed(result: CaseResult) -> float:
        return result.steps / result.cpu_seconds if cpu else result.steps_per_second

    ratios = sorted(speed(a) / speed(b) for a, b in zip(cases[case], cases[base], strict=True))
    return ratios[len(ratios) // 2]


def measure(scenario: Scenario, duration: float = 20.0, repeats: int = 3,
            method: str = "modified", settings: Settings | None = None,
            config: RunConfig | None = None) -> dict[str, Any]:
    """Measure the six cases and their ratios.

    Args:
        scenario: World and robot.
        duration: Simulated time per repeat [s]; a run that ends sooner counts what it ran.
        repeats: Repeats per case; the median is kept. The update's breakdown, too, is
            timed ``repeats`` times, each of its parts the median of them (so the parts, the
            rest of the update among them, need not add up to the median whole).
        method: Controller method of the full loop.
        settings: Controller settings.
        config: Control period and perception of the full loop.
    """
    settings = (settings or Settings()).for_world(bool(scenario.movers))
    config = config or RunConfig()
    cases: dict[str, list[CaseResult]] = {k: [] for k in (
        "floor", "naive", "trajectory", "full", "full_recording", "full_recording_inline")}
    with tempfile.TemporaryDirectory() as folder:
        # A short recorded loop first, so that no case pays for loading the compiled kernels
        # (0.2-1 s) or for starting the recording processes' server (0.5 s).
        _loop(scenario, 10 * config.control_period, config, method, settings,
              Path(folder) / "warm.mcap")
        commands, steps = _commands(scenario, duration, config, method, settings)
        for i in range(repeats):
            cases["floor"].append(_physics(scenario, duration, config, every=False))
            cases["naive"].append(_physics(scenario, duration, config, every=True))
            cases["trajectory"].append(_trajectory(scenario, commands, steps, config))
            cases["full"].append(_loop(scenario, duration, config, method, settings, None))
            cases["full_recording"].append(_loop(scenario, duration, config, method, settings,
                                                 Path(folder) / f"{i}.mcap"))
            cases["full_recording_inline"].append(_loop(
                scenario, duration, config, method, settings, Path(folder) / f"{i}-inline.mcap",
                background=False))
    median = {name: sorted(results, key=lambda r: r.seconds)[len(results) // 2]
              for name, results in cases.items()}
    result = {
        "world": scenario.name,
        "robot": str(scenario.robot_path),
        "rays": scenario.robot.ray_count,
        "obstacles": len(scenario.obstacles),
        "timestep": scenario.model.opt.timestep,
        "control_period": config.control_period,
        "duration": duration,
        "repeats": repeats,
        "mujoco_version": mujoco.__version__,
        **{name: case.to_dict() for name, case in median.items()},
        "ratio_full_vs_floor": _ratio(cases, "full", "floor"),
        "ratio_trajectory_vs_floor": _ratio(cases, "trajectory", "floor"),
        "ratio_full_vs_trajectory": _ratio(cases, "full", "trajectory"),
        "ratio_full_recording_vs_floor": _ratio(cases, "full_recording", "floor"),
        "ratio_full_recording_inline_vs_floor": _ratio(cases, "full_recording_inline", "floor"),
        "ratio_full_vs_naive": _ratio(cases, "full", "naive"),
        "cpu_ratio_full_vs_floor": _ratio(cases, "full", "floor", cpu=True),
        "cpu_ratio_full_recording_vs_floor": _ratio(cases, "full_recording", "floor", cpu=True),
    }
    parts = _median_of([_breakdown(scenario, duration, config, method, settings)
                        for _ in range(repeats)])
    with tempfile.TemporaryDirectory() as folder:
        topics = _recording_breakdown(scenario, duration, config, method, settings,
                                      Path(folder) / "topics.mcap")
    per_update = config.steps_per_update(scenario.model.opt.timestep)

    def extra(case: str, base: str) -> float:
        """The median over the repeats of ``case``'s cost per update above ``base``'s [us]."""
        costs = sorted(1e6 * per_update * (a.seconds / a.steps - b.seconds / b.steps)
                       for a, b in zip(cases[case], cases[base], strict=True))
        return costs[len(costs) // 2]

    overhead = extra("full", "floor")
    return {
        **result,
        "controller_us_per_update": overhead,
        **parts,
        "loop_us_per_update": overhead - sum(parts["update_parts_us"].values()),
        "trajectory_us_per_update": extra("trajectory", "floor"),
        "recording_us_per_update": extra("full_recording", "full"),
        "recording_inline_us_per_update": extra("full_recording_inline", "full"),
        "recording_us_per_topic": topics,
    }


def _median_of(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Each number of ``results`` (alike dicts, nested alike) as its median over them."""
    first = results[0]
    median: dict[str, Any] = {}
    for key, value in first.items():
        if isinstance(value, dict):
            median[key] = _median_of([result[key] for result in results])
        elif isinstance(value, float):
            median[key] = float(np.median([result[key] for result in results]))
        else:
            median[key] = value
    return median
