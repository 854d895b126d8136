"""Disk use of a training run and the time its checkpoints take.

Trains a run (or reads an existing one) and prints its size split into checkpoints, replay segments and the
rest (policies, metrics, figures, tensorboard), the size of each checkpoint file, and the time each
checkpoint took (timed around `Trainer.save` while it trains), then the size after `clean --keep policies`
would leave (everything but checkpoints/).

    python benchmarks/run_disk.py --preset paper --episodes 500 --out runs/disk-paper
    python benchmarks/run_disk.py --preset fast --out runs/disk-fast
    python benchmarks/run_disk.py --existing runs/disk-paper      # sizes only
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from prosthetic_grasp.experiments.training.checkpoint import CHECKPOINT_DIR, SEGMENT_DIR, list_checkpoints
from prosthetic_grasp.experiments.training.cleaning import disk_usage
from prosthetic_grasp.experiments.training.config import make_config
from prosthetic_grasp.experiments.training.trainer import start_run

sys.path.insert(0, str(Path(__file__).parent))
from machine import describe_machine  # noqa: E402


def train_timing_checkpoints(preset: str, episodes: int | None, out: Path, seed: int) -> list[float]:
    """Train the run, timing every checkpoint; returns the seconds each took."""
    trainer = start_run(make_config(preset=preset, episodes=episodes, seed=seed), out)
    save, spent = trainer.save, []

    def timed_save() -> Path:
        started = time.perf_counter()
        path = save()
        spent.append(time.perf_counter() - started)
        return path

    trainer.save = timed_save  # type: ignore[method-assign]
    trainer.run(progress=True)
    return spent


def report(run: Path) -> None:
    checkpoints = run / CHECKPOINT_DIR
    total = disk_usage(run)
    segments = disk_usage(checkpoints / SEGMENT_DIR) if (checkpoints / SEGMENT_DIR).is_dir() else 0
    ckpt = disk_usage(checkpoints) - segments if checkpoints.is_dir() else 0
    print(f"{run}: {total / 1e6:.1f} MB on disk")
    print(f"  checkpoints (networks, optimizers, generators, environment states, metrics): {ckpt / 1e6:.1f} MB "
          f"in {len(list_checkpoints(run))} file(s): "
          + ", ".join(f"{p.name} {p.stat().st_size / 1e6:.1f} MB" for p in list_checkpoints(run)))  # fmt: skip
    print(f"  replay segments: {segments / 1e6:.1f} MB")
    print(
        f"  policies, metrics, figures, tensorboard: {(total - ckpt - segments) / 1e6:.1f} MB "
        "(what 'clean --keep policies' leaves)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", default="paper")
    parser.add_argument("--episodes", type=int, default=None, help="budget (default: the preset's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--existing", type=Path, default=None, help="report on this run; train nothing")
    args = parser.parse_args()
    print(describe_machine())
    print("command: python benchmarks/run_disk.py " + " ".join(sys.argv[1:]))
    if args.existing is None:
        out = args.out or Path(f"runs/disk-{args.preset}")
        spent = train_timing_checkpoints(args.preset, args.episodes, out, args.seed)
        print(f"checkpoints: {len(spent)}, each {min(spent):.2f}-{max(spent):.2f} s (median "
              f"{sorted(spent)[len(spent) // 2]:.2f} s, total {sum(spent):.1f} s)")  # fmt: skip
        report(out)
    else:
        report(args.existing)


if __name__ == "__main__":
    main()
