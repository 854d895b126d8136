"""Which catalogue items are targets: the oracle's rate per item over pooled `solvable --objects` tables.

    python scripts/analyses/object_targets.py docs/data/objects/solvable_objects.csv \
        docs/data/objects/solvable_round_unturned.csv docs/data/objects/solvable_objects_seed80000000.csv \
        docs/data/objects/solvable_mustard_bottle_seed80000000.csv docs/data/objects/solvable_targets_seed80000000.csv \
        --out docs/data/objects/targets.json

An item is a target when the oracle grasps it in >= 90 % of >= 90 episodes (TARGET_SHARE, TARGET_MIN_EPISODES in
experiments/studies/solvability.py). Tables are pooled in the order given: an (item, seed) of a later table
replaces the same one of an earlier (solvable_round_unturned.csv re-measured the round items after they stopped
turning). Prints a Markdown table; with --out also writes it as JSON. A lab runs it on its own hand's tables.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.studies.solvability import (
    TARGET_MIN_EPISODES,
    TARGET_SHARE,
    item_targets,
    read_table,
)


def markdown(targets: dict[str, dict]) -> str:
    """One row per item, targets first, each by its oracle rate."""
    lines = ["| item | episodes | oracle | 95 % interval | target |", "|---|---|---|---|---|"]
    order = sorted(targets, key=lambda k: (not targets[k]["target"], -targets[k]["oracle_rate"]))
    for item in order:
        t = targets[item]
        low, high = t["ci95"]
        best_case = t["oracle_successes"] + TARGET_MIN_EPISODES - t["episodes"]  # every missing episode a success
        undecided = not t["target"] and t["episodes"] < TARGET_MIN_EPISODES and (
            best_case >= math.ceil(TARGET_SHARE * TARGET_MIN_EPISODES))
        verdict = "yes" if t["target"] else ("not measured enough" if undecided else "no")
        lines.append(f"| {item} | {t['episodes']} | {t['oracle_successes']} ({100 * t['oracle_rate']:.1f} %) | "
                     f"[{100 * low:.1f}, {100 * high:.1f}] | {verdict} |")  # fmt: skip
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tables", nargs="+", type=Path, help="solvable --objects tables, later ones replacing earlier")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    targets = item_targets([read_table(p) for p in args.tables])
    print(markdown(targets))
    print(f"targets ({sum(t['target'] for t in targets.values())}): "
          f"{', '.join(k for k, t in targets.items() if t['target'])}")  # fmt: skip
    if args.out:
        payload = {"rule": f"oracle >= {TARGET_SHARE:.0%} of >= {TARGET_MIN_EPISODES} episodes",
                   "tables": [str(p) for p in args.tables], "items": targets}  # fmt: skip
        atomic_write_text(args.out, json.dumps(payload, indent=1) + "\n")


if __name__ == "__main__":
    main()
