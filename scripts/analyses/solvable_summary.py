"""Overall rates of a `prosthetic-grasp solvable` table: the paper's expert, the `reach` rule, the member best on
the training subjects, and the oracle (any member), each with its 95 % Wilson interval.

    python scripts/analyses/solvable_summary.py TABLE.csv [TABLE.csv ...] [--train-subjects 01,02,03,04,05,06]
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval
from prosthetic_grasp.expert.scripted_expert import EXPERT_PRESETS, FAMILY, member_index


def rate(successes: int, n: int) -> str:
    low, high = wilson_interval(successes, n)
    return f"{100 * successes / n:.0f} % [{100 * low:.0f}, {100 * high:.0f}]"


def summary(path: Path, train: set[str]) -> str:
    rows = list(csv.DictReader(path.open()))
    n = len(rows)
    members = [[r["successes"][k] == "1" for r in rows] for k in range(len(FAMILY))]
    on_train = [sum(s for s, r in zip(m, rows, strict=True) if r["subject"] in train) for m in members]
    best = max(range(len(FAMILY)), key=lambda k: on_train[k])
    reach = member_index(EXPERT_PRESETS["reach"])
    held_out = sorted({r["subject"] for r in rows} - train)
    shown = []
    for subject in held_out:
        mine = [m for m, r in zip(members[best], rows, strict=True) if r["subject"] == subject]
        shown.append(f"{subject}: {rate(sum(mine), len(mine))}")
    per_held_out = ", ".join(shown)
    return (f"| {path.name} | {n} | {rate(sum(r['expert_success'] == 'True' for r in rows), n)} | "
            f"{rate(sum(members[reach]), n)} | {rate(sum(members[best]), n)} (member {best}; {per_held_out}) | "
            f"{rate(sum(r['solvable'] == 'True' for r in rows), n)} |")  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("tables", nargs="+", type=Path)
    parser.add_argument("--train-subjects", default="01,02,03,04,05,06", help="subjects the best member is chosen on")
    args = parser.parse_args()
    train = set(args.train_subjects.split(","))
    print("| table | reaches | paper's expert | `reach` rule | member best on the training subjects | oracle |")
    print("|---|---|---|---|---|---|")
    for table in args.tables:
        print(summary(table, train))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
