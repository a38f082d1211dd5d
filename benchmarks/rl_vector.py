"""The vector environment's steps per second against the batched loop's updates per second.

Both step ``--runs`` runs of the diffbot in the same random worlds, in one process, the physics
of all of them on a thread pool: the batched loop (``apf_mj.sim.batch.run_batch``) driving the
``modified`` field to each run's end, the vector environment (``gymnasium.make_vec`` of
``apf_mj/Navigate-v0``) driving a noisy forward twist, runs starting again as they end, in
the same worlds and in a new random world at each reset (which pays for making and compiling
it)::

    nice -n 10 python benchmarks/rl_vector.py --runs 8 --steps 400

Each is run once to load the kernels and then measured ``--repeats`` times; the best of each
is printed, and their ratio.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import gymnasium
import numpy as np

import apf_mj.rl
from apf_mj.model.resources import default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import controller_for
from apf_mj.rl.worlds import write_random_worlds
from apf_mj.sim.batch import run_batch
from apf_mj.sim.config import RunConfig


def batched_loop(files: list[Path], time_limit: float) -> float:
    """Updates per second of the batched loop over ``files``, one run each."""
    scenarios = [load_scenario(f, default_robot()) for f in files]
    controllers = [controller_for(s.robot, "modified") for s in scenarios]
    started = time.perf_counter()
    outcomes = run_batch(scenarios, controllers, RunConfig(time_limit=time_limit))
    return sum(o.iterations for o in outcomes) / (time.perf_counter() - started)


def vector_env(runs: int, steps: int, seed: int, worlds: list[Path] | None,
               speed: float = 0.6) -> float:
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
    started = time.perf_counter()
    noise = 0.3 if speed else 0.0
    for _ in range(steps):
        envs.step(np.array([speed, 0.0]) + rng.normal(0.0, noise, (runs, 2)))
    seconds = time.perf_counter() - started
    envs.close()
    return runs * steps / seconds


def main(argv: list[str] | None = None) -> int:
    """Measure both and print them with their ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    folder = Path(tempfile.mkdtemp(prefix="apf_mj_rl_bench_"))
    files = write_random_worlds(folder, range(args.runs))
    limit = args.steps * RunConfig().control_period
    batched_loop(files, 1.0), vector_env(args.runs, 10, 0, files)  # the kernels load
    loop, same, fresh, still = [], [], [], []
    for k in range(args.repeats):  # taken in turn, so that the machine's load hits all alike
        loop.append(batched_loop(files, limit))
        same.append(vector_env(args.runs, args.steps, k, files))
        fresh.append(vector_env(args.runs, args.steps, k, None))
        still.append(vector_env(args.runs, args.steps, k, files, speed=0.0))
    print(f"batched loop:                 {max(loop):6.0f} updates/s ({args.runs} runs)")
    print(f"vector env, the same worlds:  {max(same):6.0f} steps/s, ratio "
          f"{max(same) / max(loop):.2f}")
    print(f"vector env, a new random world each reset: {max(fresh):6.0f} steps/s, ratio "
          f"{max(fresh) / max(loop):.2f}")
    print(f"vector env, the same worlds, standing still: {max(still):6.0f} steps/s, ratio "
          f"{max(still) / max(loop):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
