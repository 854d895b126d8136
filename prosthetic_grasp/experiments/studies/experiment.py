"""One experiment end to end (`prosthetic-grasp experiment`): check the request, let the study plan and prepare
its trials, run the unfinished ones on an engine, and write the sweep's table, summary and figure and the study's
own report from the trials finished so far. The experiments are the registered studies (`STUDIES`, each a
study.Study): the paper's figures, the leave-one-subject-out study on recorded reaches and the daily objects."""

from __future__ import annotations

import importlib.util
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.studies import sweeps
from prosthetic_grasp.experiments.studies.daily_objects import DailyObjects
from prosthetic_grasp.experiments.studies.human_loso import LeaveOneSubjectOut
from prosthetic_grasp.experiments.studies.process_pool import check_workers, default_workers
from prosthetic_grasp.experiments.studies.study import FIGURES, Plan, Study
from prosthetic_grasp.experiments.studies.sweep_statistics import figure_png, markdown_table, summarize
from prosthetic_grasp.experiments.training.config import ConfigError
from prosthetic_grasp.experiments.training.manifest import write_manifest

ENGINES: tuple[str, ...] = ("local", "ray")
_REGISTERED: tuple[Study, ...] = (*FIGURES, LeaveOneSubjectOut(), DailyObjects())
STUDIES: dict[str, Study] = {study.name: study for study in _REGISTERED}
"""The experiments `prosthetic-grasp experiment NAME` runs, by name."""

EXPERIMENT_NAMES: tuple[str, ...] = tuple(STUDIES)


class ExperimentError(ValueError):
    """A request that cannot run (bad engine, workers, reuse source, base setting); nothing was trained."""


@dataclass
class ExperimentReport:
    """What an experiment did and where its results are."""

    out: Path
    trials: int
    finished: int
    reused: list[str] = field(default_factory=list)
    failed: list[dict[str, Any]] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    held_out: dict[str, Any] = field(default_factory=dict)  # the study's summary (human-loso: loso_summary)
    headline: str = ""  # the study's one line for the command to print
    oracle_from: dict[str, Path] = field(default_factory=dict)  # tables the study took (human-loso: oracle ones)


def _check_engine(engine: str, workers: int, address: str | None) -> None:
    if engine not in ENGINES:
        raise ExperimentError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    if address is not None and engine != "ray":
        raise ExperimentError("--address needs --engine ray")
    if address is None:  # a Ray cluster brings its own cores
        try:
            check_workers(workers)
        except ValueError as exc:
            raise ExperimentError(str(exc)) from None
    if engine == "ray":
        from prosthetic_grasp.experiments.studies.ray_engine import RayEngineError, _probe

        if importlib.util.find_spec("ray") is None:
            raise ExperimentError("--engine ray needs Ray: pip install 'prosthetic-grasp[ray]'")
        if address and address != "auto":
            try:
                _probe(address)
            except RayEngineError as exc:
                raise ExperimentError(str(exc)) from None


def _check_request(name: str, trials: list[sweeps.Trial], base: dict[str, Any], out: Path, sources: Sequence[Path],
                   report_only: bool) -> None:  # fmt: skip
    varied = sorted({k for t in trials for k, _ in t.overrides} & (set(base) | {"seed"}))
    if varied:
        raise ExperimentError(f"{name} sets {varied[0]} itself in each trial; drop --set {varied[0]}=...")
    try:  # every trial's config is checked before any trial starts
        for t in trials:
            sweeps.trial_config(t, base)
    except ConfigError as exc:
        raise ExperimentError(str(exc)) from None
    for source in sources:
        if not (source / "trials").is_dir():
            raise ExperimentError(f"--reuse {source}: no trials/ directory there; give an experiment directory")
        if source.resolve() == out.resolve():
            raise ExperimentError(f"--reuse {source} is this sweep's own --out; give another experiment directory")
    if report_only and not (out / "trials").is_dir():
        raise ExperimentError(f"--report-only: {out} has no trials yet; run the experiment first")


def run_experiment(
    name: str,
    seeds: int = 5,
    *,
    base: dict[str, Any] | None = None,
    out: Path | None = None,
    workers: int | None = None,
    engine: str = "local",
    address: str | None = None,
    reuse: Sequence[Path] = (),
    report_only: bool = False,
    progress: bool = True,
    checkpoint: str = "final",
) -> ExperimentReport:
    """Run (or resume) experiment `name` over `seeds` seeds in `out` (default runs/<name>).

    Args:
        base: train config settings for every trial (a budget, `test_episodes`, environment options, ...).
        workers: trials at once (default: this machine's cores, half of them with collector=process).
        reuse: other sweep directories whose finished trials of the same config are taken instead of retrained
            (human-loso: and their oracle tables, where their world is this study's).
        report_only: train nothing; write the results of the trials finished so far.
        checkpoint: human-loso: test each trial's final policy or its best checkpoint on the held-out subject
            (both can be asked of the same trials; each has its own files).
    Raises:
        ExperimentError: before anything is trained or written.
    """
    base = dict(base or {})
    cores_a_trial = 2 if base.get("collector") == "process" else 1  # a second process collects for each trial
    asked = workers
    workers = workers or max(default_workers() // cores_a_trial, 1)
    out = Path(out or f"runs/{name}")
    sources = [Path(d) for d in reuse]
    if name not in STUDIES:
        raise ExperimentError(f"unknown experiment {name!r}; choose one of {', '.join(STUDIES)}")
    _check_engine(engine, workers, address)
    if asked and address is None and workers * cores_a_trial > default_workers():
        raise ExperimentError(f"collector=process takes two cores a trial: --workers {workers} would need "
                              f"{cores_a_trial * workers} of this machine's {default_workers()}; use --workers "
                              f"{max(default_workers() // cores_a_trial, 1)}")  # fmt: skip
    study = STUDIES[name]
    try:
        plan: Plan = study.plan(seeds, base, checkpoint)
    except ValueError as exc:
        raise ExperimentError(str(exc)) from None
    _check_request(name, plan.trials, plan.base, out, sources, report_only)
    try:
        spec = sweeps.sweep_spec(name, seeds, plan.spec_base)
        sweeps.check_or_write_spec(out, spec)
    except ValueError as exc:
        raise ExperimentError(str(exc)) from None
    report = ExperimentReport(out, trials=len(plan.trials), finished=0)
    if not report_only:
        report.oracle_from = study.prepare(out, plan, sources, min(workers, default_workers()), progress).taken_from
    try:
        plan = study.settle(out, plan)
        trials, base, after = plan.trials, plan.base, plan.after
        if not report_only:
            sweeps.check_trained_trials(out, trials, base)
            sweeps.check_policies_kept(out, trials, base, after)
        write_manifest(out, {**spec, "checkpoint": checkpoint, "report_only": report_only})
    except ValueError as exc:
        raise ExperimentError(str(exc)) from None
    report.reused = sweeps.reuse_finished(out, trials, base, sources)

    finished = sum(sweeps.is_finished(out, t, after) for t in trials)
    bar = tqdm(total=len(trials), initial=finished, unit="trial", desc=name, disable=report_only or not progress)
    try:
        if report_only:
            results: list[dict[str, Any]] = []
        elif engine == "ray":
            from prosthetic_grasp.experiments.studies.ray_engine import RayEngineError, run_ray

            try:
                results = run_ray(out, trials, base, workers, address, on_done=lambda r: bar.update(1), after=after)
            except RayEngineError as exc:
                raise ExperimentError(str(exc)) from None
        else:
            results = sweeps.run_local(out, trials, base, workers, on_done=lambda r: bar.update(1), after=after)
    finally:
        bar.close()
    report.failed = [r for r in results if r["status"] == "failed"]
    report.finished = sum(sweeps.is_finished(out, t, after) for t in trials)
    _write_results(report, name, trials, after)
    own = study.report(out, plan)
    report.held_out = own.summary
    report.headline = own.headline
    report.files += own.files
    return report


def _write_results(report: ExperimentReport, name: str, trials: list[sweeps.Trial],
                   after: sweeps.AfterTraining | None) -> None:  # fmt: skip
    """results.csv always; summary.json, summary.md and the figure once a trial has finished."""
    out = report.out
    rows = sweeps.collect_results(out, trials, after)
    sweeps.write_results_csv(rows, out / "results.csv")
    report.files = [out / "results.csv"]
    if rows:
        settings = list(dict.fromkeys(t.setting for t in trials))
        report.summary = summarize(rows, settings)
        atomic_write_text(out / "summary.json", json.dumps(report.summary, indent=1))
        atomic_write_text(out / "summary.md", markdown_table(report.summary))
        figure_png(rows, settings, out / f"{name}.png", title=f"{name}: test return over seeds")
        report.files += [out / "summary.json", out / "summary.md", out / f"{name}.png"]
