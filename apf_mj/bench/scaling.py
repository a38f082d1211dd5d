"""``apf-mj perf --batch`` and ``--scaling``: batched runs; cost against rays, obstacles, time.

How the loop's cost grows with the rays and the obstacles, and its memory over a long run.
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
from pathlib import Path
from typing import Any

import numpy as np

from apf_mj.bench.perf import CaseResult, _loop, _physics
from apf_mj.bench.perf_parts import _lasting
from apf_mj.errors import InputError
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run
from apf_mj.sim.outcome import Outcome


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
    A goal given to :func:`load_scenario` must lie on the world's floor; MuJoCo's plane holds
    the robot up beyond the floor's drawn edge, so this one is set after the load.
    """
    from apf_mj.record.observers import run_observers

    scenario = dataclasses.replace(load_scenario(world, robot), goal=np.array([1e4, 0.0]))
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
