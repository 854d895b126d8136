"""The per-object table of docs/results.md ("A generalist"): policies of several seeds side by side per item.

    python scripts/analyses/daily_table.py docs/data/objects/solvable_objects.csv \\
        generalist=docs/data/daily/daily-seed0-objects.json,docs/data/daily/daily-seed1-objects.json,... \\
        paper-world=docs/data/daily/fast-seed0-objects.json,...

    python scripts/analyses/daily_table.py --grid generalist=docs/data/daily/daily-seed0-robustness.json,...

Each JSON is a run's RUN_DIR/objects.json (`prosthetic-grasp evaluate RUN --per-object`; the same seeds for every
run); a directory in place of the files is a `daily-objects` experiment (docs/data/daily-*), whose seeds' files
are TRIAL/evaluation-best/objects.json (robustness.json with --grid):

    python scripts/analyses/daily_table.py docs/data/objects/solvable_objects.csv cp=docs/data/daily-cp \\
        size=docs/data/daily-size

Columns: the oracle of the expert family (from the `solvable --objects` table: the seeds the object expert
was chosen on), the paper's expert, the object expert and the reach expert (from the first file that measured
each: they are the same in every file; a residual policy's file has its base expert),
then each group's median over its seeds, each seed's rate, and the 95 % Wilson interval of its pooled episodes
("-" where a group was not measured on an item; the summary lines average the items every group has and the
oracle's table holds).
With --grid, the files are RUN_DIR/robustness.json (`evaluate --robustness`): per cell, the paper's expert and
each group's median and seeds, and the cells of levels 1-2 below 90 %.
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

import numpy as np

from prosthetic_grasp.experiments.studies.daily_objects import item_counts, item_oracle
from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval


def files_of(group: str, name: str) -> list[str]:
    """The comma-separated files of a group, or each seed's `name` in a daily-objects experiment directory."""
    if Path(group).is_dir():
        return [str(p) for p in sorted(Path(group).glob(f"trials/*/evaluation-best/{name}"))]
    return group.split(",")


def rates(path: str, policy: str) -> dict[str, tuple[int, int]]:
    """item -> (successes, episodes) of `policy` in one objects.json."""
    with open(path) as f:
        return item_counts(json.load(f), policy)


def main(oracle_csv: str, groups: list[str]) -> int:
    oracle = item_oracle(Path(oracle_csv))
    named = {label: files_of(files, "objects.json") for label, files in (g.split("=", 1) for g in groups)}
    files = [f for group in named.values() for f in group]
    scripted = {}  # each scripted policy from the first file that measured it (the same seeds in every file)
    for policy in ("expert", "object expert", "reach expert"):
        found = next((r for r in (rates(f, policy) for f in files) if r), None)
        if found:
            scripted[policy] = found
    runs = {label: [rates(f, "trained") for f in files] for label, files in named.items()}
    header = ["object", "oracle", "paper's expert", *list(scripted)[1:]]
    header += [f"{g} (median; seeds; pooled 95 %)" for g in runs]
    print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
    medians: dict[str, dict[str, float]] = {g: {} for g in runs}
    for item in scripted["expert"]:
        cells = [item, f"{oracle[item]:.0%}" if item in oracle else "-"]
        cells += [f"{scripted[p][item][0] / scripted[p][item][1]:.0%}" if item in scripted[p] else "-"
                  for p in scripted]  # fmt: skip
        for group, seeds in runs.items():
            if not all(item in s for s in seeds):  # (an item this group's runs were not measured on)
                cells.append("-")
                continue
            each = [s[item][0] / s[item][1] for s in seeds]
            low, high = wilson_interval(sum(s[item][0] for s in seeds), sum(s[item][1] for s in seeds))
            medians[group][item] = statistics.median(each)
            cells.append(f"**{statistics.median(each):.0%}**; {' '.join(f'{e:.0%}' for e in each)}; "
                         f"[{100 * low:.0f}, {100 * high:.0f}]")  # fmt: skip
        print("| " + " | ".join(cells) + " |")
    common = [item for item in oracle if all(item in values for values in medians.values())]
    targets = [item for item in common if oracle[item] >= 0.9]
    for group, values in medians.items():
        met = sum(values[item] >= 0.9 for item in targets)
        print(f"{group}: mean of medians over the {len(common)} items of the oracle's table "
              f"{np.mean([values[item] for item in common]):.1%}; at >= 90 % on {met} of the {len(targets)} items the "
              f"oracle grasps at >= 90 %")  # fmt: skip
    return 0


def grid(groups: list[str]) -> int:
    runs: dict[str, list[dict[tuple[str, int, str], float]]] = {}
    for label, files in (g.split("=", 1) for g in groups):
        runs[label] = []
        for path in files_of(files, "robustness.json"):
            with open(path) as f:
                runs[label].append({(r["family"], r["level"], r["policy"]): r["success_rate"] for r in json.load(f)})
    with open(files_of(groups[0].split("=", 1)[1], "robustness.json")[0]) as f:
        cells = [(r["family"], r["level"], r["label"]) for r in json.load(f) if r["policy"] == "expert"]
    first = next(iter(runs.values()))[0]
    header = ["family", "level", "paper's expert"] + [f"{g} (median; seeds)" for g in runs]
    print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
    misses: dict[str, list[str]] = {g: [] for g in runs}
    for family, level, label in cells:
        row = [family, label, f"{first[family, level, 'expert']:.0%}"]
        for group, seeds in runs.items():
            each = [rates[family, level, "trained"] for rates in seeds]
            median = statistics.median(each)
            row.append(f"**{median:.0%}**; {' '.join(f'{e:.0%}' for e in each)}")
            if level in (1, 2) and median < 0.9:
                misses[group].append(f"{family} {label}")
        print("| " + " | ".join(row) + " |")
    for group, below in misses.items():
        print(f"{group}: {len(below)} cells of levels 1-2 below 90 %: {', '.join(below)}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "--grid":
        sys.exit(grid(sys.argv[2:]))
    if len(sys.argv) < 3:
        sys.exit("usage: python scripts/analyses/daily_table.py SOLVABLE_OBJECTS.csv LABEL=objects.json[,...] ...")
    sys.exit(main(sys.argv[1], sys.argv[2:]))
