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


def step_period(model: mujoco.MjModel, data: mujoco.MjData, nstep: int, every: bool = False
                ) -> None:
    """Step one run ``nstep`` times; unless ``every``, with the sensors on in the last only."""
    if every or nstep == 1:
        mujoco.mj_step(model, data, nstep)
        return
    opt = model.opt  # looked up once: each lookup makes a new wrapper
    flags = opt.disableflags
    opt.disableflags = flags | SENSORS_OFF
    try:
        mujoco.mj_step(model, data, nstep - 1)
    finally:
        opt.disableflags = flags
    mujoco.mj_step(model, data, 1)


def advance(episodes: Sequence[Episode], every: bool = False,
            pool: ThreadPoolExecutor | None = None, workers: int = 1) -> None:
    """Advance every episode one control period.

    Unless ``every``, the sensors are off for all but the last physics step of the period, the
    only one whose readings the controller uses. ``mj_step`` releases the GIL, so with a
    ``pool`` of several ``workers`` the episodes step on separate cores.
    """
    if len(episodes) == 1:
        one = episodes[0]
        step_period(one.scenario.model, one.data, one.nstep, every)
        return
    if not episodes:
        return
    chunks = [episodes[k::workers] for k in range(min(workers, len(episodes)))]

    def step(chunk: Sequence[Episode], last: bool) -> None:
        for e in chunk:
            nstep = e.nstep if every else (1 if last else e.nstep - 1)
            mujoco.mj_step(e.scenario.model, e.data, nstep)

    def each(last: bool) -> None:
        if len(chunks) == 1 or pool is None:
            for chunk in chunks:
                step(chunk, last)
        else:
            list(pool.map(step, chunks, [last] * len(chunks)))

    if every or episodes[0].nstep == 1:
        each(last=True)
        return
    models = [e.scenario.model for e in episodes]
    flags = [m.opt.disableflags for m in models]
    for model, flag in zip(models, flags, strict=True):
        model.opt.disableflags = flag | SENSORS_OFF
    try:
        each(last=False)
    finally:
        for model, flag in zip(models, flags, strict=True):
            model.opt.disableflags = flag
    each(last=True)
