"""Resumable sweeps of training trials over settings and seeds: the paper's figure experiments, and the engine
other studies plug into (`AfterTraining`: what a study does with a trial once it is trained).

A trial is one training run directory `OUT/trials/<setting>-seed<seed>`: a finished trial (its
`policy.pt` exists) is skipped and, like every finished run, keeps only its newest checkpoint (enough to
extend its budget with `train --resume`); an unfinished one resumes from its newest checkpoint, so an
interrupted sweep started again with the same command loses at most one checkpoint interval per trial.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import traceback
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from prosthetic_grasp.experiments.atomic_files import atomic_write_csv, atomic_write_text
from prosthetic_grasp.experiments.studies.process_pool import worker_pool

if TYPE_CHECKING:
    from prosthetic_grasp.experiments.training.config import TrainConfig

BETAS = (0.0, 0.1, 0.3, 0.5, 0.7, 0.9, 1.0)
EXPERIMENTS: dict[str, list[tuple[str, dict[str, Any]]]] = {
    "fig4a": [("RL", {"beta": 0.0}), ("RL+IL", {"beta": 0.3})],
    "fig4b": [(f"beta={b:g}", {"beta": b}) for b in BETAS],
    "fig4c": [(o, {"obs_set": o}) for o in ("O0", "O1", "O2", "O3", "O4", "O5")],
}
"""Settings of each figure: a label and the config overrides that make it."""

RESULT_FIELDS = ("setting", "seed", "epoch", "agent_episodes", "frames", "test_return", "test_success")


@dataclass(frozen=True)
class Trial:
    """One setting at one seed."""

    setting: str
    overrides: tuple[tuple[str, Any], ...]
    seed: int

    @property
    def name(self) -> str:
        slug = "".join(ch if ch.isalnum() or ch in ".-" else "_" for ch in self.setting)
        return f"{slug}-seed{self.seed}"


def make_trials(experiment: str, seeds: int) -> list[Trial]:
    """All trials of a figure, seed by seed: a sweep stopped early has every setting at its first seeds."""
    if experiment not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {experiment!r}; choose one of {', '.join(EXPERIMENTS)}")
    return [Trial(label, tuple(sorted(o.items())), s) for s in range(seeds) for label, o in EXPERIMENTS[experiment]]


def trial_dir(out: Path, trial: Trial) -> Path:
    return out / "trials" / trial.name


def trial_config(trial: Trial, base: dict[str, Any]) -> TrainConfig:
    """The validated config one trial trains: the sweep's base, the setting's overrides, the seed."""
    from prosthetic_grasp.experiments.training.config import make_config

    return make_config(**{**base, **dict(trial.overrides), "seed": trial.seed})


def is_trained(out: Path, trial: Trial) -> bool:
    return (trial_dir(out, trial) / "policy.pt").exists()


class AfterTraining(Protocol):
    """What a study does with each trial once it is trained, in the worker that trained it (leave one subject
    out: test it on the held-out subject). Picklable: it travels to the worker processes and Ray."""

    def is_done(self, out: Path, trial: Trial) -> bool:
        """Whether the step has already run for this trial (its files are there)."""
        ...

    def __call__(self, out: Path, trial: Trial, base: dict[str, Any]) -> dict[str, Any]:
        """Run it; returns what to add to the trial's result."""
        ...


def is_finished(out: Path, trial: Trial, after: AfterTraining | None = None) -> bool:
    """Trained and, where the study does something after training, done with that too. Where it does, that step's
    files are the proof: a trial tested before its policy was cleaned away, or a study rebuilt from the small files
    scripts/sync_study_docs.sh keeps, is finished without its policy (the report reads only the tests)."""
    if after is not None:
        return after.is_done(out, trial)
    return is_trained(out, trial)


IMPLEMENTATION_FIELDS = ("torch_threads",)
"""Config fields that change how a trial computes, not what it learns: ignored when matching trials to reuse."""


def _learning_settings(config: dict[str, Any]) -> dict[str, Any]:
    """What a trial's config learns with: defaults filled in for fields older versions did not save. The preset
    is left out: it is a label, and the fields it set say what the trial learns (so a run trained by hand as
    `train --preset prosthesis` is the trial of a study whose base is the human preset in the prosthesis world)."""
    from prosthetic_grasp.experiments.training.config import TrainConfig

    full = TrainConfig.from_dict(config).as_dict()
    return {k: v for k, v in full.items() if k not in (*IMPLEMENTATION_FIELDS, "preset")}


def _learning_config(config: dict[str, Any]) -> str:
    """A trial's config as a key (`_learning_settings`, as sorted JSON)."""
    return json.dumps(_learning_settings(config), sort_keys=True)


def _link_or_copy(src: str, dst: str) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def reuse_finished(out: Path, trials: list[Trial], base: dict[str, Any], sources: list[Path]) -> list[str]:
    """Bring into this sweep the finished trials of other experiment directories that trained exactly the
    config of one of its trials not yet started (fig4a's trials are fig4b's beta 0 / 0.3 and fig4c's O0).
    Files are hard-linked where the filesystem allows, else copied; returns the names of the trials reused."""
    if not sources:
        return []
    from prosthetic_grasp.experiments.training.run_dir import LOCK_NAME

    finished: dict[str, Path] = {}
    for source in sources:
        for config_file in sorted((source / "trials").glob("*/config.json")):
            if (config_file.parent / "policy.pt").exists():
                finished.setdefault(_learning_config(json.loads(config_file.read_text())), config_file.parent)
    reused = []
    for t in trials:
        dest = trial_dir(out, t)
        if dest.exists():
            continue
        key = _learning_config(trial_config(t, base).as_dict())
        if key not in finished:
            continue
        tmp = dest.with_name(f".{dest.name}.reusing")
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.copytree(finished[key], tmp, copy_function=_link_or_copy, ignore=shutil.ignore_patterns(LOCK_NAME))
        os.replace(tmp, dest)
        reused.append(t.name)
    return reused


def run_trial(out: Path, trial: Trial, base: dict[str, Any], after: AfterTraining | None = None) -> dict[str, Any]:
    """Train (or resume) one trial to its budget, then run the study's `after` step on it; returns where it
    ended. Runs in a worker process."""
    from prosthetic_grasp.experiments.training.trainer import Trainer

    if is_finished(out, trial, after):
        return {"trial": trial.name, "status": "skipped"}
    result: dict[str, Any] = {"trial": trial.name, "status": "tested"}
    if not is_trained(out, trial):
        trainer = Trainer(trial_config(trial, base), trial_dir(out, trial))
        resumed = trainer.resume()
        row = trainer.run(progress=False)
        result = {"trial": trial.name, "status": "resumed" if resumed else "trained", "test_return": row["test_return"]}
    if after is not None:
        result |= after(out, trial, base)
    return result


def _worker(out: Path, trial: Trial, base: dict[str, Any], after: AfterTraining | None) -> dict[str, Any]:
    try:
        return run_trial(out, trial, base, after)
    except Exception as exc:  # noqa: BLE001 - reported to the parent with the trial's name
        return {"trial": trial.name, "status": "failed", "error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc()}  # fmt: skip


def run_local(
    out: Path,
    trials: list[Trial],
    base: dict[str, Any],
    workers: int,
    on_done: Callable[[dict[str, Any]], None] | None = None,
    after: AfterTraining | None = None,
) -> list[dict[str, Any]]:
    """Run trials in a local process pool (spawned workers, one torch thread each), each followed by `after`."""
    pending = [t for t in trials if not is_finished(out, t, after)]
    results = [{"trial": t.name, "status": "skipped"} for t in trials if is_finished(out, t, after)]
    if not pending:
        return results
    with worker_pool(min(workers, len(pending))) as pool:
        futures = {pool.submit(_worker, out, t, base, after) for t in pending}
        while futures:
            done, futures = wait(futures, return_when=FIRST_COMPLETED)
            for f in done:
                result = f.result()
                results.append(result)
                if on_done:
                    on_done(result)
    return results


def collect_results(out: Path, trials: list[Trial], after: AfterTraining | None = None) -> list[dict[str, Any]]:
    """The tidy table: one row per test of each finished trial (an unfinished trial's last tests are not its
    final score, so it is left out until it finishes)."""
    rows = []
    for t in trials:
        metrics = trial_dir(out, t) / "metrics.csv"
        if not is_finished(out, t, after) or not metrics.exists():
            continue
        for r in csv.DictReader(metrics.open()):
            rows.append({
                "setting": t.setting, "seed": t.seed, "epoch": float(r["epoch"]),
                "agent_episodes": int(r["agent_episodes"]), "frames": int(r["frames"]),
                "test_return": float(r["test_return"]), "test_success": float(r["test_success"]),
            })  # fmt: skip
    return rows


def check_trained_trials(out: Path, trials: list[Trial], base: dict[str, Any]) -> None:
    """ValueError when a trial already started in `out` trained another config than this version would give it
    (a preset changed since): the sweep would mix the two."""
    for t in trials:
        config_file = trial_dir(out, t) / "config.json"
        if not config_file.is_file():
            continue
        saved = _learning_settings(json.loads(config_file.read_text()))
        now = _learning_settings(trial_config(t, base).as_dict())
        changed = [k for k in now if saved.get(k) != now[k]]
        if changed:
            k = changed[0]
            raise ValueError(f"{out}: trial {t.name} was trained with {k}={saved.get(k)!r}, and this version's "
                             f"settings give {k}={now[k]!r}; continuing would mix the two: use another --out "
                             "(--report-only still reports what it holds)")  # fmt: skip


def spent_budget_without_policy(out: Path, trial: Trial, base: dict[str, Any]) -> bool:
    """Whether a trial's metrics.csv says its budget was spent while its policy.pt is gone (a folder rebuilt
    from the small files scripts/sync_study_docs.sh keeps, or a policy deleted by hand)."""
    metrics = trial_dir(out, trial) / "metrics.csv"
    if is_trained(out, trial) or not metrics.is_file():
        return False
    with metrics.open(newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return False
    config = trial_config(trial, base)
    if config.frames is not None:
        return float(rows[-1]["frames"]) >= config.frames
    return config.episodes is not None and float(rows[-1]["agent_episodes"]) >= config.episodes


def check_policies_kept(out: Path, trials: list[Trial], base: dict[str, Any], after: AfterTraining | None) -> None:
    """ValueError when a trial the study still has to work on was trained to its budget but its policy is gone:
    training it again would overwrite its metrics with another run's."""
    for t in trials:
        if not is_finished(out, t, after) and spent_budget_without_policy(out, t, base):
            raise ValueError(f"{out}: trial {t.name} was trained to its budget but its policy.pt is gone (only its "
                             "small files are kept), so this step cannot run on it; give the study a folder that "
                             "holds its policies, or another --out to train afresh")  # fmt: skip


def write_results_csv(rows: list[dict[str, Any]], path: Path) -> None:
    atomic_write_csv(path, rows, RESULT_FIELDS)


def sweep_spec(experiment: str, seeds: int, base: dict[str, Any]) -> dict[str, Any]:
    """What defines a sweep; a restart with other values is refused rather than mixed in."""
    return {"experiment": experiment, "seeds": seeds, "base": base}


def check_or_write_spec(out: Path, spec: dict[str, Any]) -> None:
    path = out / "sweep.json"
    if path.exists():
        saved = json.loads(path.read_text())
        if saved["experiment"] != spec["experiment"] or saved["base"] != spec["base"]:
            raise ValueError(
                f"{out} holds a different sweep ({saved['experiment']}, {saved['base']}); use another --out"
            )
    atomic_write_text(path, json.dumps(spec, indent=1))
