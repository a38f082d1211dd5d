"""Benchmarks: suites of runs, parameter sweeps, performance, scoring, reports and plots.

:mod:`~apf_mj.bench.suite` runs every world with every method and scores it;
:mod:`~apf_mj.bench.sweep` runs grids of parameters; :mod:`~apf_mj.bench.perf` measures speed
against the physics floor; :mod:`~apf_mj.bench.barn` is the BARN challenge's protocol.
"""

from apf_mj.bench.jobs import Job, run_job
from apf_mj.bench.pool import run_jobs
from apf_mj.bench.scoring import diagnose, score_ratio

__all__ = [
    "Job",
    "diagnose",
    "run_job",
    "run_jobs",
    "score_ratio",
]
