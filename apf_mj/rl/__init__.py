"""Learned navigators on apf-mj's worlds: a Gymnasium environment, ``apf_mj/Navigate-v0``.

Importing this package registers the environment with Gymnasium (the ``rl`` extra), its
single form (:class:`~apf_mj.rl.env.NavigateEnv`) and its vector form
(:class:`~apf_mj.rl.vector.NavigateVectorEnv`, :func:`gymnasium.make_vec`'s default for it)::

    import gymnasium
    import apf_mj.rl  # noqa: F401  (or: gymnasium.make("apf_mj.rl:apf_mj/Navigate-v0"))

    env = gymnasium.make("apf_mj/Navigate-v0", suite="basic", robot="diffbot")

Several robots in one world, one agent each, make a PettingZoo ``ParallelEnv``
(:class:`~apf_mj.rl.parallel.NavigateParallelEnv`, the ``rl`` extra)::

    env = apf_mj.rl.parallel_env(worlds="swap")

Without Gymnasium the package still imports, and registers nothing. docs/rl.md tells the
spaces, the reward and how to train.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from apf_mj.rl.parallel import NavigateParallelEnv

ENV_ID = "apf_mj/Navigate-v0"
"""The environment's Gymnasium id."""

MAX_EPISODE_STEPS = 1500
"""Gymnasium's ``TimeLimit`` truncates an episode after this many steps: 30 s at 50 Hz."""


def register() -> bool:
    """Register :data:`ENV_ID` with Gymnasium, once; False if Gymnasium is not installed."""
    try:
        import gymnasium
    except ImportError:
        return False
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(ENV_ID, entry_point="apf_mj.rl.env:NavigateEnv",
                           vector_entry_point="apf_mj.rl.vector:NavigateVectorEnv",
                           max_episode_steps=MAX_EPISODE_STEPS)
    return True


def parallel_env(**kwargs: Any) -> NavigateParallelEnv:
    """The multi-agent environment of ``kwargs`` (:class:`~apf_mj.rl.parallel.NavigateParallelEnv`).

    Raises:
        ImportError: PettingZoo (the ``rl`` extra) is not installed.
    """
    from apf_mj.rl.parallel import NavigateParallelEnv

    return NavigateParallelEnv(**kwargs)


register()

__all__ = ["ENV_ID", "MAX_EPISODE_STEPS", "parallel_env", "register"]
