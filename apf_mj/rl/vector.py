"""``apf_mj/Navigate-v0`` as a vector environment: many runs stepped together in one process.

:func:`gymnasium.make_vec` makes this one for the environment (its vector entry point). Each
step drives every run's action, advances all of their physics together on a thread pool
(:func:`~apf_mj.sim.stepping.advance`, as the batched loop of :mod:`apf_mj.sim.batch` does:
``mj_step`` releases the GIL), then observes, judges and rewards each run. A run that ended
starts again at the next step (Gymnasium's ``NEXT_STEP`` autoreset), whose action it ignores.
Each run has a world source and compiled scenarios of its own, since the physics of two runs
never share a model.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from operator import is_, itemgetter
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from apf_mj.errors import ParameterError
from apf_mj.nav.params import check_count
from apf_mj.rl import MAX_EPISODE_STEPS
from apf_mj.rl.agent import actions_of
from apf_mj.rl.env import NavigateEnv
from apf_mj.sim.episode import Episode
from apf_mj.sim.policy_drivers import PolicyDrivers
from apf_mj.sim.sensing import RangefinderPerception
from apf_mj.sim.stepping import advance


def observation_length(envs: NavigateVectorEnv) -> int:
    """The length of one run's observation."""
    return int(np.prod(envs.single_observation_space.shape or (0,)))


Kept = dict[str, tuple[tuple[Any, ...], np.ndarray]]
"""What :func:`gather` kept of its last call: each key's values and the array made of them."""


def gather(infos: list[dict[str, Any] | None], kept: Kept | None = None) -> dict[str, Any]:
    """The runs' infos as a vector environment's: each key's values in an array, ``_key`` a mask.

    As :meth:`VectorEnv._add_info` makes them, one key at a time rather than one run at a time.
    Given ``kept`` (what an earlier call kept there), a key whose values are the very objects
    they were then (a run's world, its files: the same all episode long) takes a copy of the
    array made then, and the arrays made now are kept for the next call.
    """
    first = infos[0]
    if first is not None and all(info is not None and info.keys() == first.keys()
                                 for info in infos):  # every run, the same keys: at once
        return _gather_columns(first, infos, kept)  # type: ignore[arg-type]
    out: dict[str, Any] = {}
    keys = list(dict.fromkeys(k for info in infos if info is not None for k in info))
    for key in keys:
        mask = np.array([info is not None and key in info for info in infos])
        values = [info[key] if info is not None and has else None
                  for info, has in zip(infos, mask, strict=True)]
        first = values[int(np.argmax(mask))]
        kind = type(first)
        if isinstance(first, dict):
            out[key] = gather([v if has else None for v, has in zip(values, mask, strict=True)])
        elif isinstance(first, np.ndarray):
            array = np.zeros((len(values), *first.shape), dtype=first.dtype)
            for i in np.flatnonzero(mask):
                array[i] = values[i]
            out[key] = array
        elif kind in (int, float, bool) and all(type(values[i]) is kind
                                                for i in np.flatnonzero(mask)):
            out[key] = np.array([v if has else kind() for v, has in zip(values, mask,
                                                                          strict=True)])
        else:
            array = np.full(len(values), None, dtype=object)
            array[:] = values
            out[key] = array
        out[f"_{key}"] = mask
    return out


_SCALARS = (int, float, bool)
"""The Python scalars an info's array holds as numbers, as :meth:`VectorEnv._add_info` does."""


def _gather_columns(first: dict[str, Any], infos: list[dict[str, Any]], kept: Kept | None
                    ) -> dict[str, Any]:
    """:func:`gather` where every run's info has the same keys: one column per key."""
    keys = tuple(first)
    count = len(infos)
    if len(keys) > 1:
        columns = list(zip(*map(itemgetter(*keys), infos), strict=True))
    else:  # one key's getter gives the value itself, none gives nothing to gather
        columns = [tuple(info[key] for info in infos) for key in keys]
    mask = np.ones(count, dtype=bool)
    out: dict[str, Any] = {}
    for key, column in zip(keys, columns, strict=True):
        out[f"_{key}"] = mask.copy()
        was = kept.get(key) if kept is not None else None
        if was is not None and all(map(is_, column, was[0])):
            out[key] = was[1].copy()  # the same objects: the same array
            continue
        value = column[0]
        kinds = set(map(type, column))
        kind = type(value)
        if isinstance(value, dict):
            out[key] = gather(list(column))
            continue
        if isinstance(value, np.ndarray) and all(
                isinstance(v, np.ndarray) and v.shape == value.shape for v in column):
            out[key] = np.stack(column).astype(value.dtype, copy=False)
            continue  # an array may change in place: never kept
        if len(kinds) == 1 and kind in _SCALARS:
            array = np.array(column)
        elif len(kinds) == 1 and issubclass(kind, np.number):
            array = np.array(column, dtype=kind)
        else:
            array = np.empty(count, dtype=object)
            array[:] = column
        out[key] = array
        if kept is not None:
            kept[key] = (column, array.copy())
    return out


class NavigateVectorEnv(VectorEnv):
    """``num_envs`` runs of :class:`~apf_mj.rl.env.NavigateEnv`, stepped together.

    Args:
        num_envs: How many runs.
        max_episode_steps: Steps after which a run is truncated (the ``TimeLimit`` of the
            single environment) [-].
        threads: Physics threads (default: the CPUs this process may use, at most
            ``num_envs``).
        **kwargs: :class:`~apf_mj.rl.env.NavigateEnv`'s arguments, the same for every run.
    """

    def __init__(self, num_envs: int = 4, max_episode_steps: int | None = MAX_EPISODE_STEPS,
                 threads: int | None = None, **kwargs: Any) -> None:
        check_count(num_envs, "num_envs")
        check_count(max_episode_steps, "max_episode_steps", none_ok=True)
        check_count(threads, "threads", none_ok=True)
        self.envs = [NavigateEnv(**kwargs) for _ in range(num_envs)]
        first = self.envs[0]
        self.num_envs = num_envs
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, num_envs)
        self.action_space = batch_space(first.action_space, num_envs)
        self.render_mode = first.render_mode
        self.metadata = {**first.metadata, "autoreset_mode": AutoresetMode.NEXT_STEP}
        self.max_episode_steps = max_episode_steps
        self.threads = min(threads or len(os.sched_getaffinity(0)), num_envs)
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        # One set of drivers observes and drives every run, each in its slot; until the
        # first reset, the slots hold runs of the first source's probe world, never stepped.
        probe = first.probe
        self.drivers = PolicyDrivers(
            [Episode(probe, first.config) for _ in self.envs],
            [env.controller_for(probe) for env in self.envs],
            [RangefinderPerception(probe.robot) for _ in self.envs])
        for slot, env in enumerate(self.envs):
            env.share(self.drivers, slot)
        self._steps = np.zeros(num_envs, dtype=int)
        self._restart = np.zeros(num_envs, dtype=bool)
        self._size = observation_length(self)
        self._kept: Kept = {}

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start every run; run ``i`` from ``seed + i`` (or ``seed[i]``) if given."""
        if seed is None or isinstance(seed, int):
            seeds: list[int | None] = [None if seed is None else seed + i
                                       for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ParameterError(f"{len(seeds)} seeds for {self.num_envs} runs")
        observations = np.empty((self.num_envs, self._size), dtype=np.float32)
        told: list[dict[str, Any] | None] = []
        for i, env in enumerate(self.envs):
            observations[i], info = env.reset(seed=seeds[i], options=options)
            told.append(info)
        infos = gather(told, self._kept)
        self._steps[:] = 0
        self._restart[:] = False
        return observations, infos

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray, dict[str, Any]]:
        """Step every run one control period; runs that ended at the last step start again."""
        actions = actions_of(actions, self.num_envs)
        observations = np.empty((self.num_envs, self._size), dtype=np.float32)
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        told: list[dict[str, Any] | None] = [None] * self.num_envs
        going: list[int] = []
        ended: list[int] = []
        for i, env in enumerate(self.envs):
            if self._restart[i]:
                observations[i], told[i] = env.reset()
                self._steps[i] = 0
            else:
                going.append(i)
        if going:
            _, _, wheels = self.drivers.drive(going, actions[going])
            at_once = [self.envs[i].command_wheels(command)
                       for i, command in zip(going, wheels, strict=True)]
            ended = [i for i, end in zip(going, at_once, strict=True) if end]
            going = [i for i, end in zip(going, at_once, strict=True) if not end]
        stepped = advance([self.envs[i].episode for i in going], False, self._pool, self.threads)
        ended += [i for i, end in zip(going, stepped, strict=True) if end]
        going = [i for i, end in zip(going, stepped, strict=True) if not end]
        looked = self.drivers.look(going, [False] * len(going)) if going else np.zeros((0, 1))
        results = {i: self.envs[i].conclude(True) for i in ended}
        results.update((i, self.envs[i].conclude(False, looked[j])) for j, i in enumerate(going))
        for i, (obs, reward, end, cut, info) in results.items():
            observations[i], rewards[i], terminated[i], truncated[i] = obs, reward, end, cut
            self._steps[i] += 1
            if (not end and self.max_episode_steps is not None
                    and self._steps[i] >= self.max_episode_steps):
                truncated[i] = True
            told[i] = info
        infos = gather(told, self._kept)
        self._restart = terminated | truncated
        return observations, rewards, terminated, truncated, infos

    def render(self) -> tuple[Any, ...] | None:
        """Each run's picture (``rgb_array``), or None."""
        if self.render_mode is None:
            return None
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        """Close every run and the physics threads."""
        for env in self.envs:
            env.close()
        if self._pool is not None:
            self._pool.shutdown()
