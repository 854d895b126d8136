"""The same sweep trials on Ray Tune (`experiment --engine ray`), on this machine or an existing cluster.

Ray runs each trial as a function trainable that trains (or resumes) the trial's own run directory, so
resuming is ours, not Ray's: a sweep started again skips finished trials and resumes unfinished ones from
their checkpoints, whichever engine ran them before. Ray's pitfalls are handled here: the cluster is asked
for its CPUs before anything is submitted (Tune would otherwise wait forever for a trial that cannot be
placed), an address that does not answer is refused in seconds, a failed trial is reported with its
error, and Tune's files go to OUT/ray_results rather than the home directory.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from prosthetic_grasp.experiments.studies.sweeps import AfterTraining, Trial, is_finished, run_trial


class RayEngineError(RuntimeError):
    """Ray cannot run this sweep (not installed, no answer, too few resources); one line, exit code 2."""


def _probe(address: str, timeout: float = 3.0) -> None:
    """Refuse quickly when nothing listens at a `host:port` Ray address."""
    host_port = address.split("://", 1)[-1]
    host, _, port = host_port.rpartition(":")
    if not host or not port.isdigit():
        raise RayEngineError(f"--address {address!r} must be HOST:PORT (the head node's GCS port, usually 6379)")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except OSError as exc:
        reason = exc.strerror or exc
        raise RayEngineError(f"--address {address!r} does not answer ({reason}); is the Ray head running?") from None


def connect(address: str | None, workers: int) -> int:
    """Start or join Ray; returns the CPUs the cluster offers (at least `workers`)."""
    try:
        import ray
    except ImportError:
        raise RayEngineError("--engine ray needs Ray: pip install 'prosthetic-grasp[ray]'") from None
    if address and address != "auto":
        _probe(address)
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
    if address:
        ray.init(address=address, **kwargs)
    else:
        ray.init(num_cpus=workers, **kwargs)
    cpus = int(ray.cluster_resources().get("CPU", 0))
    if cpus < workers:
        ray.shutdown()
        raise RayEngineError(f"--workers {workers} is more than the {cpus} CPUs Ray offers; use at most {cpus}")
    return cpus


def run_ray(
    out: Path,
    trials: list[Trial],
    base: dict[str, Any],
    workers: int,
    address: str | None = None,
    on_done: Callable[[dict[str, Any]], None] | None = None,
    after: AfterTraining | None = None,
) -> list[dict[str, Any]]:
    """Run the unfinished trials as Ray Tune trials, at most `workers` at once, one CPU each, each followed by
    the study's `after` step."""
    from ray import tune

    out = Path(out).resolve()
    results = [{"trial": t.name, "status": "skipped"} for t in trials if is_finished(out, t, after)]
    pending = [t for t in trials if not is_finished(out, t, after)]
    if not pending:
        return results
    cpus = connect(address, workers)
    by_name = {t.name: t for t in pending}

    def trainable(config: dict[str, Any]) -> None:
        result = run_trial(out, by_name[config["trial"]], base, after)
        tune.report({k: v for k, v in result.items() if isinstance(v, int | float | str)})

    import ray

    try:
        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": 1}),
            param_space={"trial": tune.grid_search(list(by_name))},
            tune_config=tune.TuneConfig(max_concurrent_trials=min(workers, cpus)),
            run_config=tune.RunConfig(
                name=f"sweep-{time.strftime('%Y%m%d-%H%M%S')}",
                storage_path=str(out / "ray_results"),
                failure_config=tune.FailureConfig(max_failures=0),
                verbose=0,
            ),
        )
        grid = tuner.fit()
        for result in grid:  # type: ignore[attr-defined]  # ResultGrid iterates by __getitem__ and __len__
            name = result.config["trial"]
            if result.error is not None:
                error = str(result.error).strip().splitlines()
                row = {"trial": name, "status": "failed", "error": error[-1] if error else type(result.error).__name__}
            else:
                row = {"trial": name, "status": (result.metrics or {}).get("status", "trained")}
            results.append(row)
            if on_done:
                on_done(row)
    finally:
        ray.shutdown()
    return results


def map_on_ray(
    function: Callable[..., Any],
    jobs: list[tuple[Any, ...]],
    workers: int,
    address: str | None = None,
    on_done: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """`function(*job)` for every job as Ray tasks of one CPU each (the process pool's `map_in_processes` on a
    cluster); `on_done(index, result)` here as each finishes. An exception in a task is raised here."""
    if not jobs:
        return []
    connect(address, workers)
    import ray

    try:
        remote = ray.remote(num_cpus=1)(function)
        index = {remote.remote(*job): i for i, job in enumerate(jobs)}
        results: dict[int, Any] = {}
        pending = list(index)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    results[index[ref]] = ray.get(ref)
                except ray.exceptions.RayTaskError as exc:  # the task's own exception, not Ray's wrapper
                    cause = getattr(exc, "cause", None)
                    raise (cause if isinstance(cause, Exception) else exc) from None
                if on_done is not None:
                    on_done(index[ref], results[index[ref]])
    finally:
        ray.shutdown()
    return [results[i] for i in range(len(jobs))]
