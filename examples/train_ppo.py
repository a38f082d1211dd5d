"""Train a PPO navigator (Stable-Baselines3) on random worlds, then score it beside the fields.

Needs the ``rl-train`` extra (``pip install -e '.[rl-train]'``). On a 2-core machine the
default 400,000 steps took 21 minutes (324 steps/s); that was too few for PPO to learn the
task (docs/rl.md, Results). ``--timesteps`` sets more, or fewer for a quick look::

    python examples/train_ppo.py --timesteps 400000 --out logs/ppo

It writes ``model.zip`` (the policy, for ``apf-mj run --method policy:logs/ppo/model.zip``),
``monitor.csv`` (every training episode's return and length), ``learning_curve.png`` (with
the plot extra) and ``bench/`` (the policy, ``modified`` and ``escape`` on held-out random
worlds, scored by ``apf_mj.run_bench`` as ``apf-mj bench`` scores any method).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium
import numpy as np

import apf_mj
import apf_mj.rl
from apf_mj.rl.worlds import write_random_worlds


def make_env(seed: int, monitor: Path | None) -> gymnasium.Env:
    """One training environment: random worlds, no expert (it costs time), no safety layer."""
    from stable_baselines3.common.monitor import Monitor

    env = gymnasium.make(apf_mj.rl.ENV_ID, worlds="random", expert=None)
    env.reset(seed=seed)
    return Monitor(env, str(monitor) if monitor is not None else None,
                   info_keywords=("reached",))


def learning_curve(monitor: Path, picture: Path, window: int = 20
                   ) -> list[tuple[int, float, float]]:
    """Mean return and share reached per ``window`` episodes against steps; plotted if it can.

    Read from the monitors' files (``monitor*.csv``); where they lack the ``reached`` column
    (older runs), a return above 5 counts as reached: the goal's bonus alone is 10.
    """
    rows = []
    for path in sorted(monitor.parent.glob(monitor.name + "*")):
        lines = path.read_text().splitlines()[1:]  # a JSON header
        header = lines[0].split(",")
        for line in lines[1:]:
            values = dict(zip(header, line.split(","), strict=False))
            reached = values.get("reached")
            rows.append((float(values["r"]), int(values["l"]), float(values["t"]),
                         reached == "True" if reached is not None else float(values["r"]) > 5))
    rows.sort(key=lambda r: r[2])  # by wall time
    steps = np.cumsum([r[1] for r in rows])
    curve = []
    for k in range(0, len(rows) - window + 1, max(1, window // 2)):
        part = rows[k:k + window]
        curve.append((int(steps[k + window - 1]), float(np.mean([r[0] for r in part])),
                      float(np.mean([r[3] for r in part]))))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return curve
    figure, axes = plt.subplots(figsize=(6, 3.2))
    axes.plot([c[0] for c in curve], [c[1] for c in curve],
              label=f"mean return ({window} episodes)")
    axes.set_xlabel("training steps")
    axes.set_ylabel("return")
    twin = axes.twinx()
    twin.plot([c[0] for c in curve], [c[2] for c in curve], color="tab:green",
              label=f"share reached ({window} episodes)")
    twin.set_ylim(0, 1)
    figure.legend(loc="lower right", fontsize=7)
    figure.tight_layout()
    figure.savefig(picture, dpi=80)
    return curve


def main(argv: list[str] | None = None) -> int:
    """Train, save, plot and score."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=400_000, help="training steps")
    parser.add_argument("--envs", type=int, default=4, help="environments stepped together")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--heldout", type=int, default=10, help="held-out worlds to score on")
    parser.add_argument("--out", type=Path, default=Path("logs/ppo"))
    args = parser.parse_args(argv)

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)  # the physics and the learner share two cores
    args.out.mkdir(parents=True, exist_ok=True)
    monitor = args.out / "monitor"
    envs = DummyVecEnv([lambda k=k: make_env(args.seed + k, monitor.with_name(f"monitor_{k}"))
                        for k in range(args.envs)])
    model = PPO("MlpPolicy", envs, n_steps=512, batch_size=256, n_epochs=5, gamma=0.99,
                learning_rate=3e-4, seed=args.seed, device="cpu", verbose=0,
                policy_kwargs={"net_arch": [64, 64]})
    started = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    seconds = time.perf_counter() - started
    model.save(args.out / "model.zip")
    envs.close()
    curve = learning_curve(args.out / "monitor_", args.out / "learning_curve.png")
    print(f"trained {args.timesteps} steps in {seconds:.0f} s "
          f"({args.timesteps / seconds:.0f} steps/s); last curve point: "
          f"{curve[-1] if curve else 'none'}")

    # Held-out worlds: fixed seeds of the same generator, never chosen to look good.
    worlds = write_random_worlds(args.out / "heldout", range(1_000_000, 1_000_000 + args.heldout))
    policy = f"policy:{args.out / 'model.zip'}"
    summary = {}
    for label, settings in (("safety on", None), ("safety off", {"safety": 0})):
        records = apf_mj.run_bench([str(w) for w in worlds], ["modified", "escape", policy],
                                   settings=settings, time_limit=60.0)
        for method in ("modified", "escape", policy):
            mine = [r for r in records if r.method == method]
            reached = [r for r in mine if r.reached]
            summary[f"{method} ({label})"] = {
                "reached": len(reached), "collisions": sum(r.status == "collision" for r in mine),
                "runs": len(mine),
                "median_time": float(np.median([r.sim_time for r in reached])) if reached
                else None}
    (args.out / "heldout.json").write_text(json.dumps(summary, indent=1))
    for name, row in summary.items():
        print(f"{name:<45} reached {row['reached']}/{row['runs']}, collisions "
              f"{row['collisions']}, median time {row['median_time']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
