"""Clone ``escape`` from the environment's ``expert_action``: a small MLP in NumPy, with DAgger.

Needs only the ``rl`` extra (Gymnasium); the network is NumPy's. It drives the expert's
actions through random worlds and keeps each observation with the expert's action, fits a
two-layer network to them, then lets the network drive while the expert still labels what it
would have done (DAgger), and fits again::

    python examples/clone_expert.py --episodes 30 --rounds 2 --out logs/clone

It writes ``policy.npz`` (the network), ``curve.json`` and ``learning_curve.png`` (the fit's
loss by epoch and each round's success), and scores the clone beside ``modified`` and
``escape`` on held-out random worlds. The clone is a method like any other::

    APF_MJ_CLONE=logs/clone/policy.npz apf-mj run --method policy:examples/clone_expert.py:act
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

HIDDEN = 64
"""Units of each of the two hidden layers."""


def init(size: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """A network of ``size`` inputs, two tanh layers and a tanh output of two."""
    def layer(n: int, m: int) -> np.ndarray:
        return rng.normal(0.0, 1.0 / np.sqrt(n), (n, m))

    return {"w1": layer(size, HIDDEN), "b1": np.zeros(HIDDEN), "w2": layer(HIDDEN, HIDDEN),
            "b2": np.zeros(HIDDEN), "w3": layer(HIDDEN, 2), "b3": np.zeros(2)}


def forward(net: dict[str, np.ndarray], x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """The network's actions for observations ``x`` (B, D), and the layers' outputs."""
    h1 = np.tanh(x @ net["w1"] + net["b1"])
    h2 = np.tanh(h1 @ net["w2"] + net["b2"])
    return np.tanh(h2 @ net["w3"] + net["b3"]), [x, h1, h2]


def fit(net: dict[str, np.ndarray], x: np.ndarray, y: np.ndarray, epochs: int,
        rng: np.random.Generator, rate: float = 1e-3) -> list[float]:
    """Fit ``net`` to actions ``y`` (B, 2) by Adam on the squared error; each epoch's loss."""
    moments = {k: (np.zeros_like(v), np.zeros_like(v)) for k, v in net.items()}
    losses, t = [], 0
    for _ in range(epochs):
        order = rng.permutation(len(x))
        total = 0.0
        for start in range(0, len(x), 256):
            batch = order[start:start + 256]
            out, (a0, h1, h2) = forward(net, x[batch])
            error = out - y[batch]
            total += float((error ** 2).sum())
            d3 = 2 * error * (1 - out ** 2) / len(batch)
            d2 = (d3 @ net["w3"].T) * (1 - h2 ** 2)
            d1 = (d2 @ net["w2"].T) * (1 - h1 ** 2)
            grads = {"w3": h2.T @ d3, "b3": d3.sum(0), "w2": h1.T @ d2, "b2": d2.sum(0),
                     "w1": a0.T @ d1, "b1": d1.sum(0)}
            t += 1
            for k, g in grads.items():
                m, v = moments[k]
                m[:] = 0.9 * m + 0.1 * g
                v[:] = 0.999 * v + 0.001 * g * g
                net[k] -= rate * (m / (1 - 0.9 ** t)) / (np.sqrt(v / (1 - 0.999 ** t)) + 1e-8)
        losses.append(total / len(x))
    return losses


def collect(env, episodes: int, net: dict[str, np.ndarray] | None, seed: int
            ) -> tuple[np.ndarray, np.ndarray, float]:
    """Observations and the expert's actions over ``episodes``; the share that reached.

    The expert drives where ``net`` is None, else the network does and the expert labels.
    """
    xs, ys, reached = [], [], 0
    for k in range(episodes):
        obs, info = env.reset(seed=seed + k)
        while True:
            xs.append(obs)
            ys.append(info["expert_action"])
            action = info["expert_action"] if net is None else forward(net, obs[None])[0][0]
            obs, _, terminated, truncated, info = env.step(action.astype(np.float32))
            if terminated or truncated:
                reached += bool(info["reached"])
                break
    return np.array(xs), np.array(ys), reached / episodes


_loaded: dict[str, dict[str, np.ndarray]] = {}


def act(observation: np.ndarray) -> np.ndarray:
    """The clone's action: the ``policy:examples/clone_expert.py:act`` method.

    The network is read from ``$APF_MJ_CLONE`` (default ``logs/clone/policy.npz``).
    """
    path = os.environ.get("APF_MJ_CLONE", "logs/clone/policy.npz")
    if path not in _loaded:
        _loaded[path] = dict(np.load(path))
    return forward(_loaded[path], np.asarray(observation, dtype=float)[None])[0][0]


def main(argv: list[str] | None = None) -> int:
    """Collect, fit, DAgger, save, plot, score."""
    import gymnasium

    import apf_mj
    import apf_mj.rl
    from apf_mj.rl.worlds import write_random_worlds

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=30, help="expert episodes, and per round")
    parser.add_argument("--rounds", type=int, default=2, help="DAgger rounds")
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--heldout", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("logs/clone"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    env = gymnasium.make(apf_mj.rl.ENV_ID, worlds="random", expert="escape")
    x, y, expert_share = collect(env, args.episodes, None, args.seed)
    print(f"expert: reached {expert_share:.0%} of {args.episodes} episodes, {len(x)} steps")
    net = init(x.shape[1], rng)
    curve = {"loss": fit(net, x, y, args.epochs, rng), "reached": [], "steps": [len(x)]}
    for round_ in range(args.rounds + 1):
        more_x, more_y, share = collect(env, args.episodes, net,
                                        args.seed + (round_ + 1) * 10_000)
        curve["reached"].append(share)
        print(f"round {round_}: the clone reached {share:.0%}; {len(x)} labelled steps")
        if round_ == args.rounds:
            break
        x, y = np.concatenate([x, more_x]), np.concatenate([y, more_y])
        curve["steps"].append(len(x))
        curve["loss"] += fit(net, x, y, args.epochs, rng)
    env.close()
    np.savez(args.out / "policy.npz", **net)
    (args.out / "curve.json").write_text(json.dumps(curve))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        figure, (left, right) = plt.subplots(1, 2, figsize=(7, 3))
        left.plot(curve["loss"])
        left.set_xlabel("epoch (rounds one after the other)")
        left.set_ylabel("squared error")
        right.plot(range(len(curve["reached"])), curve["reached"], marker="o")
        right.set_xlabel("DAgger round")
        right.set_ylabel("reached (training worlds)")
        right.set_ylim(0, 1)
        figure.tight_layout()
        figure.savefig(args.out / "learning_curve.png", dpi=80)
    except ImportError:
        pass

    os.environ["APF_MJ_CLONE"] = str(args.out / "policy.npz")
    worlds = write_random_worlds(args.out / "heldout", range(1_000_000, 1_000_000 + args.heldout))
    policy = f"policy:{Path(__file__).resolve()}:act"
    records = apf_mj.run_bench([str(w) for w in worlds], ["modified", "escape", policy],
                               time_limit=60.0)
    for method in ("modified", "escape", policy):
        mine = [r for r in records if r.method == method]
        reached = [r.sim_time for r in mine if r.reached]
        print(f"{method:<45} reached {len(reached)}/{len(mine)}, collisions "
              f"{sum(r.status == 'collision' for r in mine)}, median time "
              f"{np.median(reached) if reached else float('nan'):.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
