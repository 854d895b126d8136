"""Speed of reach for the learned policies of a leave-one-subject-out study (docs/results.md, "Speed of reach").

    python scripts/analyses/loso_speed.py runs/human-loso-residual --stretches 1.5,2.0,2.5,3.0 --workers 2 \\
        --out docs/data/human-loso-residual/speed.json \\
        --tables 1.5=docs/data/human-reaches/solvable_reaches_stretch1.5.csv,...

Each trial's final policy (OUT/trials/holdout-SUBJECT-seedS) is tested once on every reach of its held-out
subject at each time stretch, at the reach's grasp-point seed: the seeds of `prosthetic-grasp solvable
--time-stretch F`, whose per-reach tables (--tables) give the `reach` expert and the oracle on the same
episodes. The output JSON holds one row per (trial, stretch); it is rewritten after each and a rerun skips
the rows it holds, so a killed run goes on where it stopped. Prints the table: per stretch, the expert, the
oracle and the learned policy (mean over trials of held-out success, and the 95 % Wilson interval of the
pooled episodes).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.studies.human_loso import held_out_episodes
from prosthetic_grasp.experiments.studies.process_pool import map_in_processes
from prosthetic_grasp.experiments.studies.solvability import member_success, read_table
from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval
from prosthetic_grasp.experiments.training.trained_policy import load_run_policy
from prosthetic_grasp.expert.scripted_expert import EXPERT_PRESETS, member_index


def trial_runs(study: Path) -> list[tuple[str, str, Path]]:
    """(trial name, held-out subject, run directory) of every trained trial of the study."""
    runs = []
    for run in sorted((study / "trials").glob("holdout-*-seed*")):
        if (run / "policy.pt").is_file():
            runs.append((run.name, run.name.split("-")[1], run))
    return runs


def measure(name: str, subject: str, run: str, stretch: float) -> dict[str, Any]:
    """One trial's final policy on each reach of its held-out subject at time stretch `stretch`."""
    policy = load_run_policy(run, "final")  # its file holds the run's config: the world it was trained in
    seed = int(policy.config["seed"])
    rows = held_out_episodes(policy, policy.env_options.replace(time_stretch=stretch), subject, seed)
    return {"trial": name, "subject": subject, "seed": seed, "stretch": stretch,
            "successes": int(sum(r["success"] for r in rows)), "episodes": len(rows),
            "outcomes": {o: sum(r["outcome"] == o for r in rows) for o in {r["outcome"] for r in rows}}}  # fmt: skip


def table_rates(path: str, subjects: set[str]) -> tuple[float, float]:
    """The `reach` expert's and the oracle's success over the reaches of `subjects` in a per-reach table."""
    rows = [r for r in read_table(Path(path)) if r["subject"] in subjects]
    matrix = member_success(rows)
    return float(matrix[:, member_index(EXPERT_PRESETS["reach"])].mean()), float(matrix.max(1).mean())


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study", type=Path, help="the study's --out directory")
    parser.add_argument("--stretches", default="1.5,2.0,2.5,3.0", help="comma-separated time stretches")
    parser.add_argument("--workers", type=int, default=1, help="processes")
    parser.add_argument("--out", type=Path, required=True, help="JSON of the rows (resumed when it exists)")
    parser.add_argument("--tables", default="", help="STRETCH=solvable table CSV,... for the expert and oracle")
    args = parser.parse_args(argv)
    try:
        stretches = [float(s) for s in args.stretches.split(",")]
        tables = dict(item.split("=", 1) for item in args.tables.split(",") if item)
    except ValueError:
        print("--stretches takes numbers (1.5,2.0) and --tables STRETCH=PATH pairs", file=sys.stderr)
        return 2
    runs = trial_runs(args.study)
    if not runs:
        print(f"{args.study}: no trained trials under trials/ (run 'prosthetic-grasp experiment human-loso')",
              file=sys.stderr)  # fmt: skip
        return 2
    done = json.loads(args.out.read_text()) if args.out.is_file() else []
    have = {(r["trial"], r["stretch"]) for r in done}
    jobs = [(name, subject, str(run), s) for s in stretches for name, subject, run in runs if (name, s) not in have]

    def save(index: int, row: dict[str, Any]) -> None:
        done.append(row)
        atomic_write_text(args.out, json.dumps(sorted(done, key=lambda r: (r["stretch"], r["trial"])), indent=1))
        print(f"{row['trial']} at {row['stretch']}: {row['successes']}/{row['episodes']}", flush=True)

    map_in_processes(measure, jobs, args.workers, on_done=save)
    print("\n| time stretch | `reach` expert | oracle | learned (mean over trials; pooled 95 %) | trials |")
    print("|---|---|---|---|---|")
    for s in stretches:
        rows = [r for r in done if r["stretch"] == s]
        subjects = {r["subject"] for r in rows}
        expert, oracle = table_rates(tables[str(s)], subjects) if str(s) in tables else (float("nan"),) * 2
        k, n = sum(r["successes"] for r in rows), sum(r["episodes"] for r in rows)
        low, high = wilson_interval(k, n)
        mean = np.mean([r["successes"] / r["episodes"] for r in rows])
        print(f"| {s} | {expert:.1%} | {oracle:.1%} | {mean:.1%} [{low:.0%}, {high:.0%}] | {len(rows)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
