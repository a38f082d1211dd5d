"""Benchmarks: suites of runs, parameter sweeps, performance, scoring, reports and plots.

:mod:`~apf_mj.bench.suite` plans every world with every method, :mod:`~apf_mj.bench.jobs` runs
and scores one, :mod:`~apf_mj.bench.pool` runs many over processes and
:mod:`~apf_mj.bench.outputs` writes a bench's files. :mod:`~apf_mj.bench.sweep` plans grids of
parameters, :mod:`~apf_mj.bench.executors` runs them, :mod:`~apf_mj.bench.resume` finishes a
stopped sweep and :mod:`~apf_mj.bench.pairs` writes its tables. :mod:`~apf_mj.bench.perf`
measures speed against the physics floor; :mod:`~apf_mj.bench.barn` is the BARN challenge's
protocol.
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
