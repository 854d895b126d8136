"""`prosthetic-grasp clean`: shrink finished runs, alone or as the trials of a sweep, to what they are used for.

Kept always: the policies (policy.pt, best_policy.pt), config.json, metrics.csv, the figures and tensorboard/.
`keep="resumable"` (the default) also keeps the newest checkpoint and the replay segments it needs, so
`train --resume RUN --episodes N` can still extend the run bit for bit; `keep="policies"` removes checkpoints/
entirely. A run that is not finished, or that another process is training (its lock), is never touched.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import torch

from prosthetic_grasp.experiments.atomic_files import remove_unfinished_writes
from prosthetic_grasp.experiments.training.checkpoint import CHECKPOINT_DIR, list_checkpoints, prune_checkpoints
from prosthetic_grasp.experiments.training.run_dir import KEEP, RunDirError, RunInUseError, lock_run_dir


@dataclass
class CleanReport:
    """What `clean` did: bytes freed, runs shrunk, runs left alone and why."""

    freed: int = 0
    cleaned: list[Path] = field(default_factory=list)
    skipped: list[tuple[Path, str]] = field(default_factory=list)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready (`clean --json`)."""
        return {"freed_bytes": self.freed, "cleaned": [str(p) for p in self.cleaned],
                "skipped": [{"run": str(p), "reason": reason} for p, reason in self.skipped]}  # fmt: skip


def disk_usage(path: Path) -> int:
    """Bytes of the files under `path`."""
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink())


def unfinished_reason(run_dir: Path) -> str | None:
    """Why a run is not finished (None when it is): no final policy, or a checkpoint newer than it."""
    policy = run_dir / "policy.pt"
    if not policy.is_file():
        return "not finished (no policy.pt)"
    checkpoints = list_checkpoints(run_dir)
    if checkpoints:
        newest = int(checkpoints[0].stem.split("_")[1])
        frames = torch.load(policy, weights_only=False).get("frames", 0)
        if newest > frames:
            return f"being extended (a checkpoint at {newest} frames, the policy at {frames})"
    return None


def clean_run(run_dir: Path, keep: str = "resumable") -> int:
    """Shrink one finished run; returns the bytes freed. RunDirError when it is not finished, RunInUseError
    when another process trains it."""
    if keep not in KEEP:
        raise ValueError(f"unknown --keep {keep!r}; choose one of {', '.join(KEEP)}")
    reason = unfinished_reason(run_dir)
    if reason:
        raise RunDirError(f"{run_dir} is {reason}; clean keeps unfinished runs whole")
    lock = lock_run_dir(run_dir, "prosthetic-grasp clean")
    try:
        before = disk_usage(run_dir)
        remove_unfinished_writes(run_dir)
        if keep == "policies":
            shutil.rmtree(run_dir / CHECKPOINT_DIR, ignore_errors=True)
        else:
            prune_checkpoints(run_dir, 1)
        return before - disk_usage(run_dir)
    finally:
        lock.close()


def clean(path: Path, keep: str = "resumable") -> CleanReport:
    """Shrink a run directory, or every finished trial of a sweep directory (its unfinished trials and
    those being trained are left alone and reported). RunDirError when `path` is neither."""
    if keep not in KEEP:
        raise ValueError(f"unknown --keep {keep!r}; choose one of {', '.join(KEEP)}")
    report = CleanReport()
    if (path / "config.json").is_file():
        report.freed = clean_run(path, keep)
        report.cleaned.append(path)
        return report
    if not ((path / "sweep.json").is_file() and (path / "trials").is_dir()):
        raise RunDirError(f"{path} is neither a run directory (config.json) nor a sweep directory (sweep.json, "
                          "trials/); give one written by 'train' or 'experiment'")  # fmt: skip
    for trial in sorted(p for p in (path / "trials").iterdir() if p.is_dir()):
        try:
            report.freed += clean_run(trial, keep)
            report.cleaned.append(trial)
        except (RunDirError, RunInUseError) as exc:
            report.skipped.append((trial, str(exc)))
    return report


def describe(report: CleanReport) -> str:
    """One line per run left alone, then what was freed."""
    lines = [f"left alone: {reason}" for _, reason in report.skipped]
    lines.append(f"freed {report.freed / 1e6:.1f} MB in {len(report.cleaned)} run(s)")
    return "\n".join(lines)
