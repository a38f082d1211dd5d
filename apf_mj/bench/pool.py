"""Many runs over worker processes, with a progress bar, that an interrupt or a signal ends.

:func:`run_jobs` is the pool that ``apf-mj bench`` and the sweep's local executor share; the
progress bar (:func:`showing_progress`, :func:`tick`) is also the Ray executor's. A worker
never outlives the process that started it (:func:`watch_parent`), and an interrupt ends the
runs under way (:func:`end_workers`).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Any, TypeVar, overload

from apf_mj.bench.guard import GUARD, check_main_guard
from apf_mj.bench.jobs import Job, run_job
from apf_mj.bench.records import RunRecord
from apf_mj.errors import ApfMjError

_J = TypeVar("_J")
_R = TypeVar("_R", RunRecord, dict, list[dict])


@overload
def run_jobs(jobs: Sequence[Job], workers: int, progress: bool,
             runner: Callable[[Job], RunRecord] = ...,
             on_result: Callable[[int, RunRecord], None] | None = ...,
             total: int | None = ..., costs: Sequence[float] | None = ...
             ) -> list[RunRecord]: ...


@overload
def run_jobs(jobs: Sequence[_J], workers: int, progress: bool, runner: Callable[[_J], _R],
             on_result: Callable[[int, _R], None] | None = ...,
             total: int | None = ..., costs: Sequence[float] | None = ...) -> list[_R]: ...


def run_jobs(jobs: Sequence[Any], workers: int, progress: bool,
             runner: Callable[[Any], RunRecord | dict | list[dict]] = run_job,
             on_result: Callable[[int, Any], None] | None = None,
             total: int | None = None, costs: Sequence[float] | None = None) -> list[Any]:
    """Run ``jobs`` over ``workers`` processes (in this one if 1), in the order given back.

    Args:
        jobs: What to run.
        workers: Processes to use.
        progress: Whether to show a progress bar on stderr.
        runner: The function that runs one job (module-level, so it can be pickled); it may
            return a list of records for a job that is several runs.
        on_result: Told each job's index and result as soon as it is done.
        total: Runs in all, for the progress bar (default: one per job).
        costs: An estimate of each job's cost; the pool takes the costliest first, so the last
            jobs to finish are short ones and no worker idles long at the end.
    """
    results: list[RunRecord | dict | list[dict] | None] = [None] * len(jobs)
    workers = max(1, min(workers, len(jobs)))
    with showing_progress(total or len(jobs), progress) as bar:
        if workers <= 1:
            for i, job in enumerate(jobs):
                result = runner(job)
                _raise_if_interrupted(result)
                results[i] = result
                if on_result is not None:
                    on_result(i, results[i])
                tick(bar, results[i])
        else:
            check_main_guard(f"jobs={workers}")  # spawned workers import the main script
            context = multiprocessing.get_context("spawn")
            order = range(len(jobs)) if costs is None else sorted(
                range(len(jobs)), key=lambda i: -costs[i])
            with ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                     initializer=watch_parent, initargs=(os.getpid(),)) as pool:
                try:
                    futures = {pool.submit(runner, jobs[i]): i for i in order}
                    for future in as_completed(futures):
                        i = futures[future]
                        results[i] = future.result()
                        if on_result is not None:
                            on_result(i, results[i])
                        tick(bar, results[i])
                except BaseException as exc:
                    # Interrupted: start nothing more, and end the runs under way now.
                    workers_now = list((getattr(pool, "_processes", None) or {}).values())
                    pool.shutdown(wait=False, cancel_futures=True)
                    end_workers(workers_now)
                    if isinstance(exc, BrokenProcessPool):
                        raise ApfMjError(
                            "a worker process ended before its runs did (killed, out of "
                            f"memory, or a script's call outside {GUARD})") from None
                    raise
    return [r for r in results if r is not None]


def _raise_if_interrupted(result: RunRecord | dict | list[dict]) -> None:
    """A run that a signal ended (in this process) ends the whole set of runs."""
    for record in result if isinstance(result, list) else [result]:
        values = record.to_dict() if isinstance(record, RunRecord) else record
        if values.get("status") == "interrupted":
            raise KeyboardInterrupt(values.get("detail") or "SIGINT")


PARENT_POLL = 0.5
"""How often a worker checks that the process that started it is alive [s]."""


def watch_parent(parent: int) -> None:
    """In a worker: exit as soon as ``parent`` is gone (killed outright, say), never linger.

    On Linux the kernel sends the worker SIGKILL when its parent dies; elsewhere, and as a
    second line, a daemon thread polls the parent's id.
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:
        os._exit(1)

    def poll() -> None:
        while True:
            time.sleep(PARENT_POLL)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=poll, name="apf-mj-parent-watch", daemon=True).start()


def end_workers(processes: Sequence[multiprocessing.Process]) -> None:
    """Terminate a pool's worker processes and wait for them (an interrupt or a signal)."""
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)
        if process.is_alive():
            process.kill()


@contextmanager
def showing_progress(total: int, shown: bool) -> Iterator[Any]:
    """A progress bar on stderr for ``total`` runs, closed when the block ends; None if not shown.

    Yields:
        The bar, for :func:`tick`, or None.
    """
    if not shown:
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=total, unit="run", file=sys.stderr, dynamic_ncols=True)
    try:
        yield bar
    finally:
        bar.close()


def tick(bar, record: RunRecord | dict | list[dict] | None) -> None:
    """Advance ``bar`` (if any) by one finished run, or by each of a list of runs."""
    if bar is None or record is None:
        return
    for one in record if isinstance(record, list) else [record]:
        values = one.to_dict() if isinstance(one, RunRecord) else one
        bar.set_postfix_str(f"{values['world']} {values['method']}: {values['status']}",
                            refresh=False)
        bar.update(1)

