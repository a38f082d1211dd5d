"""``apf-mj perf``: how close a headless run comes to the cost of its physics.

Four cases on the same compiled world and robot, each run several times, median kept:

1. ``floor``: ``mj_step`` with sensors disabled except in the last step of each control period
   (one ray evaluation per controller update) and constant wheel commands: the least work that
   gives the controller its readings.
2. ``naive``: ``mj_step`` with every sensor at every step, no controller.
3. ``full``: the closed loop (perception, field, drive, scoring), no recording.
4. ``full_recording``: the closed loop recording to MCAP.

A benchmark, not a test: its numbers depend on the machine.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco

from apf_mj.methods import Settings, make_controller
from apf_mj.sim import RunConfig, _advance, run
from apf_mj.world import Scenario


@dataclass(frozen=True)
class CaseResult:
    """One case's median over its repeats.

    Attributes:
        seconds: Wall time [s].
        steps: Physics steps taken.
        sim_time: Simulated time [s].
    """

    seconds: float
    steps: int
    sim_time: float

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
                "realtime_factor": self.realtime_factor}


def _physics(scenario: Scenario, duration: float, config: RunConfig, every: bool) -> CaseResult:
    model = scenario.model
    data = scenario.make_data()
    nstep = config.steps_per_update(model.opt.timestep)
    updates = round(duration / (nstep * model.opt.timestep))
    robot = scenario.robot
    data.ctrl[list(robot.actuators)] = 0.5 * robot.drive.max_wheel_speed, \
        0.4 * robot.drive.max_wheel_speed
    started = time.perf_counter()
    for _ in range(updates):
        _advance(model, data, nstep, every)
    seconds = time.perf_counter() - started
    return CaseResult(seconds, updates * nstep, float(data.time))


def _loop(scenario: Scenario, duration: float, config: RunConfig, method: str,
          settings: Settings, record: Path | None) -> CaseResult:
    robot = scenario.robot
    controller = make_controller(method, robot.drive, robot.radius, robot.half_width, settings,
                                 robot.outline)
    observers = []
    if record is not None:
        import foxglove

        from apf_mj.recording import McapRecording
        from apf_mj.topics import Publisher

        context = foxglove.Context()
        observers = [Publisher(context), McapRecording(record, context)]
    limited = RunConfig(**{**config.__dict__, "time_limit": duration,
                           "stuck_window": 2 * duration})
    started = time.perf_counter()
    outcome = run(scenario, controller, limited, observers)
    seconds = time.perf_counter() - started
    steps = round(outcome.sim_time / scenario.model.opt.timestep)
    return CaseResult(seconds, steps, outcome.sim_time)


def measure(scenario: Scenario, duration: float = 20.0, repeats: int = 3,
            method: str = "modified", settings: Settings | None = None,
            config: RunConfig | None = None) -> dict[str, object]:
    """Measure the four cases and their ratios.

    Args:
        scenario: World and robot.
        duration: Simulated time per repeat [s]; a run that ends sooner counts what it ran.
        repeats: Repeats per case; the median is kept.
        method: Controller method of the full loop.
        settings: Controller settings.
        config: Control period and perception of the full loop.
    """
    settings = settings or Settings()
    config = config or RunConfig()
    cases: dict[str, list[CaseResult]] = {k: [] for k in
                                          ("floor", "naive", "full", "full_recording")}
    with tempfile.TemporaryDirectory() as folder:
        for i in range(repeats):
            cases["floor"].append(_physics(scenario, duration, config, every=False))
            cases["naive"].append(_physics(scenario, duration, config, every=True))
            cases["full"].append(_loop(scenario, duration, config, method, settings, None))
            cases["full_recording"].append(_loop(scenario, duration, config, method, settings,
                                                 Path(folder) / f"{i}.mcap"))
    median = {name: sorted(results, key=lambda r: r.seconds)[len(results) // 2]
              for name, results in cases.items()}
    floor, full, recorded = median["floor"], median["full"], median["full_recording"]
    updates = full.steps / config.steps_per_update(scenario.model.opt.timestep)
    per_floor_update = floor.seconds / (floor.steps
                                        / config.steps_per_update(scenario.model.opt.timestep))
    return {
        "world": scenario.name,
        "robot": str(scenario.robot_path),
        "rays": scenario.robot.ray_count,
        "obstacles": len(scenario.obstacles),
        "timestep": scenario.model.opt.timestep,
        "control_period": config.control_period,
        "duration": duration,
        "repeats": repeats,
        "mujoco_version": mujoco.__version__,
        **{name: result.to_dict() for name, result in median.items()},
        "ratio_full_vs_floor": full.steps_per_second / floor.steps_per_second,
        "ratio_full_recording_vs_floor": recorded.steps_per_second / floor.steps_per_second,
        "ratio_full_vs_naive": full.steps_per_second / median["naive"].steps_per_second,
        "controller_us_per_update": 1e6 * (full.seconds / updates - per_floor_update),
        "recording_us_per_update": 1e6 * (recorded.seconds - full.seconds) / updates,
    }
