"""Stepping the physics one control period, for one run or many.

MuJoCo evaluates every sensor at every step; the controller reads them once per period. The
sensors are off for all but the last step of each period (:data:`SENSORS_OFF`), which skips
the ray casts nobody reads and leaves the readings, and so the run, the same.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Protocol

import mujoco
import numpy as np

from apf_mj.nav.jit import kernel

if TYPE_CHECKING:
    from apf_mj.sim.episode import Episode

SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
"""The ``disableflags`` bit that turns the sensors off for the steps nobody reads."""


def step_period(model: mujoco.MjModel, data: mujoco.MjData, nstep: int, every: bool = False,
                opt: mujoco.MjOption | None = None) -> None:
    """Step one run ``nstep`` times; unless ``every``, with the sensors on in the last only.

    ``opt`` is ``model.opt``, for a caller that keeps it (each lookup makes a new wrapper).
    """
    if every or nstep == 1:
        mujoco.mj_step(model, data, nstep)
        return
    if opt is None:
        opt = model.opt
    flags = opt.disableflags
    opt.disableflags = flags | SENSORS_OFF
    try:
        mujoco.mj_step(model, data, nstep - 1)
    finally:
        opt.disableflags = flags
    mujoco.mj_step(model, data, 1)


def single_steps(model: mujoco.MjModel, data: mujoco.MjData, nstep: int, every: bool = False,
                 opt: mujoco.MjOption | None = None) -> Iterator[int]:
    """:func:`step_period` a physics step at a time: yields after each step, its number.

    The same steps, sensors on in the last only unless ``every``, so that a caller may check
    the state between them (contacts) and stop early, and the run is the same if it does not.
    """
    if opt is None:
        opt = model.opt
    flags = opt.disableflags
    for k in range(nstep):
        opt.disableflags = flags if (every or k == nstep - 1) else flags | SENSORS_OFF
        try:
            mujoco.mj_step(model, data, 1)
        finally:
            opt.disableflags = flags
        yield k


def advance(episodes: Sequence[Episode], every: bool = False,
            pool: ThreadPoolExecutor | None = None, workers: int = 1) -> list[bool]:
    """Advance every episode one control period (:meth:`Episode.advance`); which ones ended.

    ``mj_step`` releases the GIL, so with a ``pool`` of several ``workers`` the episodes step
    on separate cores, each of ``workers`` shares of them on one thread. Each run has its own
    model and data, so its steps are the same on whichever thread they are taken, and the same
    as one after the other on the caller's.
    """
    if pool is None or len(episodes) < 2:
        return [episode.advance(every) for episode in episodes]
    shares = [episodes[k::workers] for k in range(min(workers, len(episodes)))]
    ended = [False] * len(episodes)
    for k, share in enumerate(pool.map(_advance_all, shares, [every] * len(shares))):
        ended[k::workers] = share
    return ended


def _advance_all(episodes: Sequence[Episode], every: bool) -> list[bool]:
    return [episode.advance(every) for episode in episodes]


class Physics(Protocol):
    """What advances the runs of :func:`~apf_mj.sim.loop.step_runs` one control period."""

    def advance(self, going: Sequence[int]) -> list[bool]:
        """Step the runs ``going`` (indices into the episodes) one period; which ones ended.

        A run that ended in the period has been ended (:meth:`Episode.end`); the loop then
        gives its outcome.
        """
        ...  # pragma: no cover

    def close(self) -> None:
        """Let go of what the stepping holds (threads)."""
        ...  # pragma: no cover


class OwnPhysics:
    """Runs of their own physics each: every run advances on its own (:meth:`Episode.advance`).

    With several ``threads`` and runs, on a pool of threads (:func:`advance`).
    """

    def __init__(self, episodes: Sequence[Episode], every: bool = False, threads: int = 1
                 ) -> None:
        """Advance ``episodes``, sensors every step if ``every``, on ``threads`` threads."""
        self.episodes, self.every, self.threads = episodes, every, threads
        self._pool = ThreadPoolExecutor(max_workers=threads) if threads > 1 and len(
            episodes) > 1 else None

    def advance(self, going: Sequence[int]) -> list[bool]:
        """Step each run ``going`` one period; which ones ended."""
        episodes, every = self.episodes, self.every
        if self._pool is None:
            return [episodes[i].advance(every) for i in going]
        return advance([episodes[i] for i in going], every, self._pool, self.threads)

    def close(self) -> None:
        """Shut the pool of threads down."""
        if self._pool is not None:
            self._pool.shutdown()


_WARNING_NAMES = {
    int(kind): name for name, kind in mujoco.mjtWarning.__members__.items()
    if kind != mujoco.mjtWarning.mjNWARNING
}


def first_warning(data: mujoco.MjData) -> str | None:
    """Name of the first MuJoCo warning raised so far, else None."""
    raised = data.warning.number
    if not raised.any():
        return None
    return _WARNING_NAMES[int(np.flatnonzero(raised)[0])]


@kernel
def all_finite(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether every entry of ``a`` and of ``b`` is finite."""
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    for i in range(b.shape[0]):
        if not math.isfinite(b[i]):
            return False
    return True


WARNED, NOT_FINITE = -1, -2
""":func:`divergence`'s answers when the last period's physics diverged."""


@kernel
def divergence(warnings: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> int:
    """How the last physics steps ended: 0 if well.

    :data:`WARNED` if MuJoCo has warned (any of ``warnings``, ``MjData.warning.number``),
    else :data:`NOT_FINITE` if ``qpos`` or ``qvel`` holds a non-finite value.
    """
    for i in range(len(warnings)):
        if warnings[i] != 0:
            return WARNED
    if not all_finite(qpos, qvel):
        return NOT_FINITE
    return 0
