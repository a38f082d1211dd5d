"""Where a sweep's runs go: an executor, and the records it sends back.

- ``local`` (default): the process pool that ``bench`` uses (:mod:`apf_mj.bench.pool`);
- ``ray``: Ray tasks, on a local Ray instance or on the cluster at ``--address`` (the ``ray``
  extra).

Workers send back the outcome records only (no trajectories or recordings; recording is off
unless asked for, and then each run writes its own MCAP file under the output folder). The
records hold no wall-clock figures, so the same sweep gives the same records under either
executor.
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Sequence

from apf_mj.bench import jobs, pool
from apf_mj.bench.records import WALL_CLOCK
from apf_mj.bench.resume import ResultLog
from apf_mj.bench.sweep import SweepRun
from apf_mj.errors import InputError


def run_one(run: SweepRun) -> dict:
    """Run and score one sweep run; its record without trajectory or wall-clock figures."""
    return run_some([run])[0]


def run_some(runs: Sequence[SweepRun]) -> list[dict]:
    """Run and score sweep runs, batched together when there are several (a worker's task).

    A batch gives each run the record it has alone (:func:`apf_mj.bench.jobs.run_job_batch`).
    """
    for run in runs:
        if run.job.record is not None:
            run.job.record.parent.mkdir(parents=True, exist_ok=True)
    scored = jobs.run_job_batch([r.job for r in runs]) if len(runs) > 1 else \
        [jobs.run_job(runs[0].job)]
    records = [one.to_dict() for one in scored]
    for run, record in zip(runs, records, strict=True):
        for name in ("trail", *WALL_CLOCK):
            record.pop(name, None)
        record.update(run_id=run.run_id, seed=run.seed, **dict(run.params))
        if run.job.record is not None:
            record["recording"] = str(run.job.record)
    return records


def tasks(plan_runs: Sequence[SweepRun], todo: Sequence[int], batch: int) -> list[list[int]]:
    """The runs at ``todo`` as worker tasks, in plan order.

    Runs of a field method go in batches of up to ``batch`` runs of one method and robot; every
    other run (``escape``) is a task of its own.
    """
    from apf_mj.sim.batch import batchable_method

    groups: dict[tuple, list[int]] = {}
    out: list[list[int]] = []
    for i in todo:
        job = plan_runs[i].job
        if batch > 1 and batchable_method(job.method):
            group = groups.setdefault((job.method, job.robot), [])
            group.append(i)
            if len(group) == batch:
                out.append(groups.pop((job.method, job.robot)))
        else:
            out.append([i])
    return out + list(groups.values())


def execute_local(units: Sequence[Sequence[SweepRun]], workers: int, progress: bool,
                  on_result: Callable[[int, list[dict]], None]) -> None:
    """Run the tasks ``units`` on this machine's process pool (the one ``bench`` uses)."""
    pool.run_jobs(units, workers, progress, runner=run_some, on_result=on_result,
                   total=sum(len(u) for u in units))


def check_ray(address: str | None) -> None:
    """Fail early, before a sweep starts, if Ray is missing or ``address`` has no listener.

    Ray itself waits minutes for an unreachable cluster; a ``HOST:PORT`` (or
    ``ray://HOST:PORT``) address is probed with a plain TCP connection first.

    Raises:
        InputError: Ray is not installed, or nothing listens at the address.
    """
    try:
        import ray  # noqa: F401
    except ImportError:
        raise InputError("the Ray executor needs Ray, which is not installed: "
                         "pip install 'apf-mj[ray]'") from None
    if address is None or address == "auto":
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit():
        raise InputError(f"Ray address {address}: expected auto, HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=5.0).close()
    except OSError as exc:
        raise InputError(f"Ray address {address}: no Ray cluster answers there "
                         f"({exc.strerror or exc})") from None


def execute_ray(units: Sequence[Sequence[SweepRun]], workers: int, progress: bool,
                on_result: Callable[[int, list[dict]], None], address: str | None = None) -> None:
    """Run the tasks ``units`` as Ray tasks, one CPU each.

    Args:
        units: What to run: lists of runs, each one task.
        workers: CPUs of the local Ray instance started when no ``address`` is given.
        progress: Whether to show a progress bar on stderr.
        on_result: Told each task's index and records as soon as it is done.
        address: A Ray cluster to join (``auto``, ``HOST:PORT`` or ``ray://HOST:PORT``).

    Raises:
        InputError: Ray is not installed, or the cluster cannot be joined.
    """
    check_ray(address)
    import ray

    try:
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        where = f"Ray cluster {address}" if address else "local Ray instance"
        raise InputError(f"{where}: cannot start Ray: {str(exc).splitlines()[0]}") from None
    try:
        with pool.showing_progress(sum(len(u) for u in units), progress) as bar:
            task = ray.remote(num_cpus=1, max_retries=2)(run_some)
            pending = {task.remote(list(unit)): i for i, unit in enumerate(units)}
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    records = ray.get(ref)
                    on_result(pending.pop(ref), records)
                    pool.tick(bar, records)
    finally:
        ray.shutdown()


def execute(plan_runs: Sequence[SweepRun], todo: Sequence[int], log: ResultLog,
            executor: str, workers: int, address: str | None, progress: bool,
            batch: int = 1) -> int:
    """Run the runs at indices ``todo``, appending each record to ``log`` as it arrives.

    Args:
        plan_runs: The sweep's runs.
        todo: Indices of the runs to do.
        log: Where the records go.
        executor: ``local`` or ``ray``.
        workers: Processes, or CPUs of a local Ray instance.
        address: The Ray cluster to join, if any.
        progress: Whether to show a progress bar.
        batch: Runs of a field method per batched task (1: every run alone).

    Returns:
        How many runs were done.
    """
    units = [[plan_runs[i] for i in unit] for unit in tasks(plan_runs, todo, batch)]
    count = 0

    def keep(_: int, records: list[dict]) -> None:
        nonlocal count
        # A run a signal cut short (a Ctrl-C reaches the workers too) is not done: resume
        # runs it again.
        finished = [r for r in records if r.get("status") != "interrupted"]
        for record in finished:
            log.append(record)
        count += len(finished)

    if executor == "ray":
        execute_ray(units, workers, progress, keep, address)
    else:
        execute_local(units, workers, progress, keep)
    return count
