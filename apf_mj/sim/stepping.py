"""Stepping the physics one control period, for one run or many.

MuJoCo evaluates every sensor at every step; the controller reads them once per period. The
sensors are off for all but the last step of each period (:data:`SENSORS_OFF`), which skips
the ray casts nobody reads and leaves the readings, and so the run, the same.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

import mujoco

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
