"""Simulation: sensing from MuJoCo and the loop that closes it through ``mj_step``.

:mod:`~apf_mj.sim.sensing` reads the rangefinders (or the oracle) and the exact clearance;
:mod:`~apf_mj.sim.loop` steps one run; :mod:`~apf_mj.sim.batch` steps many together.
"""

from apf_mj.sim.batch import run_batch
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import Observer, StepInfo, run
from apf_mj.sim.outcome import Outcome, Status

__all__ = [
    "Observer",
    "Outcome",
    "RunConfig",
    "Status",
    "StepInfo",
    "run",
    "run_batch",
]
