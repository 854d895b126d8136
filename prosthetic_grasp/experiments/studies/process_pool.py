"""Studies spread over this machine's cores: spawned worker processes that end with their parent."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, TypeVar

R = TypeVar("R")


def default_workers() -> int:
    """The cores this process may use."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def check_workers(workers: int) -> None:
    """ValueError, in the words of `--workers`, when `workers` is more than this machine's cores."""
    cores = default_workers()
    if workers > cores:
        raise ValueError(f"--workers {workers} is more than the {cores} cores this machine gives; use at most {cores}")


def die_with_parent() -> None:
    """On Linux, end this worker when the process that started it dies (a `kill PID` of a sweep would otherwise
    leave workers training on; the run-directory lock keeps a restarted sweep from training a trial twice)."""
    import ctypes
    import signal
    import sys

    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError):
            ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def start_evaluation_worker() -> None:
    """A worker that evaluates policies: it ends with its parent and runs PyTorch on one thread."""
    import torch

    die_with_parent()
    torch.set_num_threads(1)


@contextlib.contextmanager
def worker_pool(workers: int, initializer: Callable[[], None] = die_with_parent) -> Iterator[ProcessPoolExecutor]:
    """A pool of `workers` spawned processes. Left normally, it waits for its jobs; left by an exception (a job's
    error, or Ctrl-C / SIGINT to this process alone) it ends its workers at once and drops the queued jobs,
    instead of waiting for every running one to finish (a trial can take an hour)."""
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), initializer=initializer)
    try:
        yield pool
    except BaseException:
        for process in list((getattr(pool, "_processes", None) or {}).values()):  # CPython's worker table
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def map_in_processes(
    function: Callable[..., R],
    jobs: Sequence[tuple[Any, ...]],
    workers: int,
    on_done: Callable[[int, R], None] | None = None,
) -> list[R]:
    """`function(*job)` for every job, the results in job order; `on_done(index, result)` as each finishes.

    With `workers` <= 1 (or one job) the jobs run here, one after another; otherwise in that many spawned
    processes (`start_evaluation_worker`), so `function` and the jobs must be picklable.
    """
    results: dict[int, R] = {}

    def finish(index: int, result: R) -> None:
        results[index] = result
        if on_done is not None:
            on_done(index, result)

    if workers <= 1 or len(jobs) <= 1:
        for index, job in enumerate(jobs):
            finish(index, function(*job))
    else:
        with worker_pool(min(workers, len(jobs)), start_evaluation_worker) as pool:
            futures = {pool.submit(function, *job): index for index, job in enumerate(jobs)}
            for future in as_completed(futures):
                finish(futures[future], future.result())
    return [results[index] for index in range(len(jobs))]
