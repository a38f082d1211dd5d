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

import dataclasses
import math
import multiprocessing
import os
import re
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from apf_mj.errors import InputError
from apf_mj.model.world import Scenario, load_scenario
from apf_mj.nav import jit
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import make_perception, run
from apf_mj.sim.outcome import Outcome
from apf_mj.sim.sensing import Clearance
from apf_mj.sim.stepping import step_period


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
        step_period(model, data, nstep, every)
    seconds = time.perf_counter() - started
    return CaseResult(seconds, updates * nstep, float(data.time))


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
    started = time.perf_counter()
    for command in commands:  # the run's periods; its last may be short, at the time limit
        if left <= 0:
            break
        data.ctrl[:] = command
        step_period(model, data, min(nstep, left))
        left -= nstep
    seconds = time.perf_counter() - started
    return CaseResult(seconds, steps - max(left, 0), float(data.time))


def _lasting(config: RunConfig, duration: float) -> RunConfig:
    """``config`` for a run of ``duration`` simulated seconds that is never stopped as stuck."""
    return dataclasses.replace(config, time_limit=duration, stuck_window=2 * duration)


def _loop(scenario: Scenario, duration: float, config: RunConfig, method: str,
          settings: Settings, record: Path | None, background: bool = True) -> CaseResult:
    robot = scenario.robot
    controller = controller_for(robot, method, settings)
    from apf_mj.record.observers import run_observers

    observers = run_observers(record, background=background).observers
    started = time.perf_counter()
    outcome = run(scenario, controller, _lasting(config, duration), observers)
    seconds = time.perf_counter() - started
    steps = round(outcome.sim_time / scenario.model.opt.timestep)
    return CaseResult(seconds, steps, outcome.sim_time)


class _Timed:
    """Stands in for ``target``, timing every call of its method ``name``."""

    def __init__(self, target: object, name: str) -> None:
        self._target, self._name, self.seconds, self.calls = target, name, 0.0, 0

        def timed(*args: object, **kwargs: object) -> object:
            started = time.perf_counter()
            try:
                return getattr(target, name)(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - started
                self.calls += 1

        setattr(self, name, timed)

    def __getattr__(self, attribute: str) -> Any:
        return getattr(self._target, attribute)


class _TimedFunction:
    """Calls ``function``, adding up the time it takes."""

    def __init__(self, function: Callable[..., Any]) -> None:
        self.function, self.seconds = function, 0.0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        started = time.perf_counter()
        try:
            return self.function(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - started


def _breakdown(scenario: Scenario, duration: float, config: RunConfig, method: str,
               settings: Settings) -> dict[str, Any]:
    """The parts of an update [us], from one timed run, under ``update_parts_us``.

    ``perception`` (the rays read and grouped), ``controller`` (its whole update: field, drive
    and safety layer, and for ``escape`` its map and plans) and ``clearance`` (the loop's
    clearance for its guard and the least clearance). ``update_plans_us`` is the plans alone,
    within the controller's time. What the loop spends beyond these and the physics is
    :func:`measure`'s ``loop_us_per_update``.
    """
    jit.compile_all()  # the timers below stand in for methods that call kernels
    controller = controller_for(scenario.robot, method, settings)
    perception = make_perception(scenario, config, Clearance(scenario), controller.reach)
    sensing = _Timed(perception, "sense")
    steering = _Timed(controller, "update")
    original = Clearance.nearest_below
    clearance = _TimedFunction(original)

    def nearest_below(self: Clearance, data: mujoco.MjData, past: float) -> float:
        return clearance(self, data, past)

    Clearance.nearest_below = nearest_below  # type: ignore[method-assign]
    try:
        run(scenario, steering, _lasting(config, duration),  # type: ignore[arg-type]
            perception=sensing)
    finally:
        Clearance.nearest_below = original  # type: ignore[method-assign]
    updates = max(steering.calls, 1)
    plans = 1e6 * getattr(controller, "plan_seconds", 0.0) / updates
    return {"update_plans_us": plans, "update_parts_us": {
        "perception": 1e6 * sensing.seconds / max(sensing.calls, 1),
        "controller": 1e6 * steering.seconds / updates,
        "clearance": 1e6 * clearance.seconds / updates}}


_TOPIC_PARTS = {"/tf": "_publish_tf", "/robot/pose": "_publish_pose", "/scan": "_publish_scan",
                "/apf/forces": "_publish_forces", "/apf/state and /wheels": "_publish_json",
                "/scene/path (trail)": "_extend_trail", "/scene/path": "_publish_path",
                "/scene/obstacles and /scene/robot": "_publish_scene"}
"""The recording's topics, each with the method of the publisher that builds and writes it."""


def _recording_breakdown(scenario: Scenario, duration: float, config: RunConfig, method: str,
                         settings: Settings, path: Path) -> dict[str, float]:
    """The recording's work per update [us], topic by topic, from one run recorded in-process.

    Each topic's time is that of building its messages and writing them to the MCAP file
    (serialised and compressed as they are logged); what is left of the recording's cost
    (``(other)``) is the publisher's own bookkeeping (the capture of the update's numbers
    included) and the file's chunks being flushed. A recording process does the same work.
    """
    from apf_mj.record.observers import run_observers
    from apf_mj.record.publisher import Publisher

    controller = controller_for(scenario.robot, method, settings)
    observers = run_observers(path, background=False).observers
    publisher = next(o for o in observers if isinstance(o, Publisher))
    parts = {topic: _TimedFunction(getattr(publisher, name))
             for topic, name in _TOPIC_PARTS.items()}
    for topic, name in _TOPIC_PARTS.items():
        setattr(publisher, name, parts[topic])
    stepping = _TimedFunction(publisher.on_step)
    publisher.on_step = stepping  # type: ignore[method-assign]
    outcome = run(scenario, controller, _lasting(config, duration), observers)
    updates = max(outcome.iterations, 1)
    split = {topic: 1e6 * part.seconds / updates for topic, part in parts.items()}
    split["(other)"] = 1e6 * stepping.seconds / updates - sum(split.values())
    return split


def _ratio(cases: dict[str, list[CaseResult]], case: str, base: str) -> float:
    """The median over the repeats of ``case``'s speed over ``base``'s in the same repeat.

    The cases of a repeat run one after the other, so a machine whose speed drifts (a shared
    virtual machine) moves both alike; a ratio of medians would pair different moments.
    """
    ratios = sorted(a.steps_per_second / b.steps_per_second
                    for a, b in zip(cases[case], cases[base], strict=True))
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
    settings = settings or Settings()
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


def _runs_identical(a: Outcome, b: Outcome) -> bool:
    x, y = a.to_dict(), b.to_dict()
    return all(x[k] == y[k] for k in x if k not in ("wall_time", "realtime_factor"))


def measure_batch(world: Path, robot: Path, runs: int = 8, duration: float = 20.0,
                  method: str = "modified", threads: int | None = None) -> dict[str, Any]:
    """Throughput of ``runs`` runs one after another against the same runs batched.

    The runs differ in ``eta`` (1 to 4), so they take different paths and end at different
    times, as in a sweep.

    Args:
        world: World file.
        robot: Robot file.
        runs: Runs in the batch.
        duration: Time limit of each run [s].
        method: ``classic`` or ``modified``.
        threads: Physics threads of the batch (default: the CPUs available).
    """
    from apf_mj.sim.batch import run_batch

    etas = np.linspace(1.0, 4.0, runs)
    settings = [Settings().with_values({"eta": float(e)}) for e in etas]
    config = _lasting(RunConfig(), duration)
    scenarios = [load_scenario(world, robot) for _ in range(runs)]
    started = time.perf_counter()
    alone = []
    for scenario, s in zip(scenarios, settings, strict=True):
        alone.append(run(scenario, controller_for(scenario.robot, method, s), config))
    single_wall = time.perf_counter() - started
    scenarios = [load_scenario(world, robot) for _ in range(runs)]
    controllers = [controller_for(s.robot, method, c)
                   for s, c in zip(scenarios, settings, strict=True)]
    started = time.perf_counter()
    batched = run_batch(scenarios, controllers, config, threads=threads)
    batch_wall = time.perf_counter() - started
    steps = sum(round(o.sim_time / scenarios[0].model.opt.timestep) for o in alone)
    return {"runs": runs, "method": method, "threads": threads or len(os.sched_getaffinity(0)),
            "steps": steps,
            "single_wall_time": single_wall, "single_steps_per_second": steps / single_wall,
            "batch_wall_time": batch_wall, "batch_steps_per_second": steps / batch_wall,
            "ratio_batch_vs_single": single_wall / batch_wall,
            "identical_outcomes": all(_runs_identical(a, b)
                                      for a, b in zip(alone, batched, strict=True))}


def _ring_robot(robot: Path, rays: int, folder: Path) -> Path:
    """A copy of a ring robot (``<replicate count=...>``) with ``rays`` rays."""
    text = robot.read_text()
    pattern = re.compile(r'<replicate count="\d+" euler="0 0 [^"]+"')
    if not pattern.search(text):
        raise InputError(f"{robot}: no <replicate> ring of rays to resize")
    path = folder / f"{robot.stem}_{rays}_rays.xml"
    path.write_text(pattern.sub(f'<replicate count="{rays}" euler="0 0 {2 * math.pi / rays!r}"',
                                text, count=1))
    return path


def _posts_world(count: int, folder: Path, seed: int = 0) -> Path:
    """``count`` cylinders at random, 10 % of an open square's floor, start and goal free."""
    rng = np.random.default_rng(seed)
    radius = 0.15
    side = max(6.0, math.sqrt(count * math.pi * radius**2 / 0.1))
    posts: list[np.ndarray]
    posts, start, goal = [], np.array([-side / 2 + 1, 0.0]), np.array([side / 2 - 1, 0.0])
    while len(posts) < count:
        xy = rng.uniform(-side / 2, side / 2, 2)
        if min(np.linalg.norm(xy - start), np.linalg.norm(xy - goal)) > 1.0:
            posts.append(xy)
    geoms = "\n".join(f'    <geom name="post_{i}" type="cylinder" size="{radius} 0.5" '
                      f'pos="{x:.3f} {y:.3f} 0.5"/>' for i, (x, y) in enumerate(posts))
    path = folder / f"posts_{count}.xml"
    path.write_text(f"""<mujoco model="posts_{count}">
  <worldbody>
    <geom name="floor" type="plane" size="{side} {side} 0.05"/>
    <site name="start" pos="{start[0]:.3f} 0 0"/>
    <site name="goal" pos="{goal[0]:.3f} 0 0"/>
{geoms}
  </worldbody>
</mujoco>
""")
    return path


def _memory(field: str = "VmRSS") -> float:
    """A memory figure of this process from ``/proc/self/status`` [MB].

    ``VmRSS`` is the resident memory now, ``VmHWM`` its peak since the process started.
    """
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1e3
    raise OSError(f"/proc/self/status has no {field}")


def _case(world: Path, robot: Path, duration: float, method: str) -> dict[str, float]:
    """One scaling case (median of 3), in its own process so that its peak memory is its own."""
    scenario = load_scenario(world, robot)
    config = RunConfig()

    def median(results: list[CaseResult]) -> CaseResult:
        return sorted(results, key=lambda r: r.seconds)[len(results) // 2]

    floor = median([_physics(scenario, duration, config, every=False) for _ in range(3)])
    full = median([_loop(scenario, duration, config, method, Settings(), None)
                   for _ in range(3)])
    nstep = config.steps_per_update(scenario.model.opt.timestep)
    per_update = (full.seconds / full.steps - floor.seconds / floor.steps) * nstep
    return {"rays": scenario.robot.ray_count, "obstacles": len(scenario.obstacles),
            "floor_steps_per_second": floor.steps_per_second,
            "full_steps_per_second": full.steps_per_second,
            "ratio_full_vs_floor": full.steps_per_second / floor.steps_per_second,
            "controller_us_per_update": 1e6 * per_update,
            "peak_rss_mb": _memory("VmHWM")}


class _MemoryProbe:
    """Samples resident memory every ``every`` simulated seconds."""

    samples: list[tuple[float, float]]

    def __init__(self, every: float) -> None:
        self.every, self.samples, self._next = every, [], 0.0

    def on_start(self, scenario, controller, config) -> None:
        """Nothing to prepare."""

    def on_step(self, info) -> None:
        """Sample when due."""
        if info.time >= self._next:
            self.samples.append((info.time, _memory()))
            self._next += self.every

    def on_end(self, outcome) -> None:
        """Nothing to finish."""


def _long_run(world: Path, robot: Path, duration: float, method: str) -> dict[str, Any]:
    """A recorded run of ``duration`` simulated seconds, memory sampled along the way.

    The goal is put 10 km away, so the robot keeps driving for the whole run; the run keeps
    the default stuck window, so nothing it keeps is meant to grow with the run's length.
    """
    from apf_mj.record.observers import run_observers

    scenario = load_scenario(world, robot, goal=(1e4, 0.0))
    controller = controller_for(scenario.robot, method)
    probe = _MemoryProbe(duration / 30)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "long.mcap"
        config = RunConfig(time_limit=duration)
        outcome = run(scenario, controller, config, [*run_observers(path).observers, probe])
        size = path.stat().st_size / 1e6
    rss = [m for _, m in probe.samples]
    tenth = max(1, len(rss) // 10)
    return {"sim_time": outcome.sim_time, "status": outcome.status,
            "path_length": outcome.path_length, "recording_mb": size,
            "rss_mb_first_tenth": float(np.mean(rss[:tenth])),
            "rss_mb_last_tenth": float(np.mean(rss[-tenth:])),
            "rss_mb_max": max(rss), "samples": probe.samples}


def scaling(robot: Path, world: Path, long_world: Path, duration: float = 10.0,
            method: str = "modified", long_duration: float = 1800.0,
            progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """How the cost grows with rays, obstacles and run length.

    Each case runs in a fresh process, so its peak memory (``peak_rss_mb``) is its own.

    Args:
        robot: A ring robot to resize to 36, 180 and 360 rays.
        world: The world of the ray cases.
        long_world: The world of the long run, in which the goal is put 10 km away.
        duration: Simulated time per case [s].
        method: Controller method.
        long_duration: Simulated time of the recorded long run [s].
        progress: Told the name of each case as it starts.
    """
    context = multiprocessing.get_context("spawn")
    result: dict[str, Any] = {"duration": duration, "method": method}
    with tempfile.TemporaryDirectory() as name, ProcessPoolExecutor(1, mp_context=context,
                                                                     max_tasks_per_child=1) as pool:
        folder = Path(name)
        cases = [("rays", rays, world, _ring_robot(robot, rays, folder))
                 for rays in (36, 180, 360)]
        cases += [("obstacles", n, _posts_world(n, folder), robot) for n in (10, 100, 1000)]
        for kind, n, w, r in cases:
            if progress:
                progress(f"{kind} {n}")
            result.setdefault(kind, []).append(pool.submit(_case, w, r, duration, method).result())
        if progress:
            progress(f"long run {long_duration:g} s")
        result["long_run"] = pool.submit(_long_run, long_world, robot, long_duration,
                                         method).result()
    return result
