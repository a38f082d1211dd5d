"""The vector environment's steps per second against the batched loop's updates per second.

Both step ``--runs`` runs of the diffbot in the same random worlds, in one process, the physics
of all of them on a thread pool: the batched loop (``apf_mj.sim.batch.run_batch``) driving the
``modified`` field to each run's end, the vector environment (``gymnasium.make_vec`` of
``apf_mj/Navigate-v0``) driving a noisy forward twist, runs starting again as they end, in
the same worlds and in a new random world at each reset (which pays for making and compiling
it), and standing still. The noisy twist's physics costs more than the field's smooth one,
so the same loop (``apf_mj.sim.loop.step_runs``, the runs together, their physics on the
threads) also drives that very twist as a ``policy:`` method, the runs ending where they
end: the environment against it is its own cost alone::

    nice -n 10 python benchmarks/rl_vector.py --runs 8 --steps 300 --repeats 3

Each is run once to load the kernels and then measured ``--repeats`` times, taken in turn; the
best of each is printed, and its ratio to the batched loop's (and to the loop's own driving
the same twist): by the wall clock, and per second of this process's CPU time (all its
threads), which what other processes on a shared machine take from it moves far less.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import gymnasium
import numpy as np

import apf_mj.rl
from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.model.resources import default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.nav.policy import PolicyController
from apf_mj.rl.worlds import write_random_worlds
from apf_mj.sim.batch import run_batch
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode
from apf_mj.sim.loop import step_runs
from apf_mj.sim.policy_drivers import PolicyDrivers
from apf_mj.sim.sensing import RangefinderPerception

SPEED, NOISE = 0.6, 0.3
"""The agent's twist: this much of the top speed ahead, with normal noise of this deviation
on both parts (of the normalised action)."""


Rates = tuple[float, float]
"""Steps per second of the wall clock, and per second of the process's CPU time."""


class Clock:
    """The wall clock and the process's CPU time (all its threads) since it was made [s]."""

    def __init__(self) -> None:
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def rates(self, steps: int) -> Rates:
        """``steps`` over the wall-clock and CPU seconds since the start [1/s]."""
        return (steps / (time.perf_counter() - self.wall),
                steps / max(time.process_time() - self.cpu, 1e-9))


def batched_loop(files: list[Path], time_limit: float) -> Rates:
    """Updates per second of the batched loop over ``files``, one run each."""
    scenarios = [load_scenario(f, default_robot()) for f in files]
    controllers = [controller_for(s.robot, "modified") for s in scenarios]
    clock = Clock()
    outcomes = run_batch(scenarios, controllers, RunConfig(time_limit=time_limit))
    return clock.rates(sum(o.iterations for o in outcomes))


def twist_loop(files: list[Path], time_limit: float, seed: int) -> Rates:
    """Updates per second of the loop driving the agent's noisy twist over ``files``.

    Through :class:`~apf_mj.sim.policy_drivers.PolicyDrivers`, as ``policy:`` methods run,
    without the safety layer (as the environment's default), all runs together on the
    threads; a run that ends stays ended.
    """
    rng = np.random.default_rng(seed)

    def twist(observation: np.ndarray) -> np.ndarray:
        return np.array([SPEED, 0.0]) + rng.normal(0.0, NOISE, 2)

    scenarios = [load_scenario(f, default_robot()) for f in files]
    config = RunConfig(time_limit=time_limit)
    settings = Settings().with_values({"safety": 0})
    controllers = []
    for scenario in scenarios:
        controller = controller_for(scenario.robot, "policy:math:cos", settings)
        assert isinstance(controller, PolicyController)
        controller.policy = twist
        controller.reset()
        controllers.append(controller)
    episodes = [Episode(s, config) for s in scenarios]
    drivers = PolicyDrivers(episodes, controllers,
                            [RangefinderPerception(s.robot) for s in scenarios])
    clock = Clock()
    outcomes = step_runs(episodes, drivers, [c.method for c in controllers],
                         [[] for _ in scenarios], threads=len(os.sched_getaffinity(0)))
    return clock.rates(sum(o.iterations for o in outcomes))


def vector_env(runs: int, steps: int, seed: int, worlds: list[Path] | None,
               speed: float = SPEED) -> Rates:
    """Steps per second of the vector environment, ``runs`` runs for ``steps`` steps.

    In ``worlds`` (compiled once per run, then kept), or in a new random world at each reset;
    the twist is ``speed`` ahead with noise, or nothing at all where ``speed`` is 0.
    """
    envs = gymnasium.make_vec(apf_mj.rl.ENV_ID, num_envs=runs, expert=None,
                              worlds=[str(w) for w in worlds] if worlds else "random")
    envs.reset(seed=seed)
    for _ in range(steps // 4 if speed else 0):  # most runs have started again once
        envs.step(np.tile([1.0, 0.0], (runs, 1)))
    envs.reset(seed=seed)
    rng = np.random.default_rng(seed)
    noise = NOISE if speed else 0.0
    clock = Clock()
    for _ in range(steps):
        envs.step(np.array([speed, 0.0]) + rng.normal(0.0, noise, (runs, 2)))
    rates = clock.rates(runs * steps)
    envs.close()
    return rates


def main(argv: list[str] | None = None) -> int:
    """Measure both and print them with their ratio."""
    parser = common.Parser(prog="rl_vector.py", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=common.count, default=8)
    parser.add_argument("--steps", type=common.count, default=400)
    parser.add_argument("--repeats", type=common.count, default=3)
    args = parser.parse_args(argv)
    folder = Path(tempfile.mkdtemp(prefix="apf_mj_rl_bench_"))
    files = write_random_worlds(folder, range(args.runs))
    limit = args.steps * RunConfig().control_period
    # The kernels load.
    batched_loop(files, 1.0), twist_loop(files, 0.2, 0), vector_env(args.runs, 10, 0, files)
    loop, twisted, same, fresh, still = [], [], [], [], []
    for k in range(args.repeats):  # taken in turn, so that the machine's load hits all alike
        loop.append(batched_loop(files, limit))
        twisted.append(twist_loop(files, limit, k))
        same.append(vector_env(args.runs, args.steps, k, files))
        fresh.append(vector_env(args.runs, args.steps, k, None))
        still.append(vector_env(args.runs, args.steps, k, files, speed=0.0))
    for k, clock in enumerate(("wall clock", "CPU time")):
        best, driven = (max(r[k] for r in rows) for rows in (loop, twisted))
        print(f"per second of {clock}:")
        print(f"  batched loop, modified:       {best:6.0f} updates/s ({args.runs} runs)")
        print(f"  the loop, the noisy twist:    {driven:6.0f} updates/s, ratio "
              f"{driven / best:.2f}")
        for name, rows in (("the same worlds", same), ("a new random world each reset", fresh),
                           ("the same worlds, standing still", still)):
            rate = max(r[k] for r in rows)
            print(f"  vector env, {name}: {rate:6.0f} steps/s, ratio {rate / best:.2f}"
                  + (f" (to the loop's noisy twist {rate / driven:.2f})" if rows is same else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(guarded(main, "rl_vector.py"))
