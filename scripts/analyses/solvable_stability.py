"""Is a reach's solvability a property of the reach? Two per-reach tables of the same recordings, each tried at
its own grasp point (`prosthetic-grasp solvable --seed A` and `--seed B`), compared member by member.

    python scripts/analyses/solvable_stability.py docs/data/human-reaches/solvable_reaches.csv \
        docs/data/human-reaches/solvable_reaches_seed71000000.csv

Per subject: the oracle (some member grasps) on each table and on both, the fixed member (best on all of the
first table) on each, and a per-recording choice made on one table and tried on the other: the member with the
best overall rate among those that grasped the recording there (the fixed one where none did), averaged over
both directions. The last is what knowing each recording buys once the grasp point is new; the oracle also
counts the luck of one trial.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from prosthetic_grasp.experiments.studies.solvability import member_success, read_table


def member_matrix(rows: list[dict], names: list[str]) -> np.ndarray:
    """(reaches, members) successes of the reaches `names`, in that order."""
    by_name = {row["reach"]: row for row in rows}
    return member_success([by_name[name] for name in names]).astype(bool)


def chosen_elsewhere(choose_on: np.ndarray, try_on: np.ndarray, rate: np.ndarray, fixed: int) -> np.ndarray:
    """Success on `try_on` of the member chosen per reach on `choose_on` (best `rate` among those that grasped)."""
    out = np.empty(len(choose_on), bool)
    for i, row in enumerate(choose_on):
        members = np.flatnonzero(row)
        out[i] = try_on[i, members[np.argmax(rate[members])]] if len(members) else try_on[i, fixed]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("first", type=Path, help="per-reach table (solvable's CSV)")
    parser.add_argument("second", type=Path, help="a table of the same reaches at other grasp points (--seed)")
    args = parser.parse_args(argv)
    for path in (args.first, args.second):
        if not path.is_file():
            print(f"error: {path} is not a file; write it with 'prosthetic-grasp solvable --out {path}'",
                  file=sys.stderr)  # fmt: skip
            return 2
    first, second = read_table(args.first), read_table(args.second)
    names = sorted({r["reach"] for r in first} & {r["reach"] for r in second})
    if not names:
        print(f"error: {args.first} and {args.second} share no reach; run both on the same recordings",
              file=sys.stderr)  # fmt: skip
        return 2
    a, b = member_matrix(first, names), member_matrix(second, names)
    rate = member_success(first).mean(0)
    fixed = int(rate.argmax())
    subjects = np.array([name.split("_")[0] for name in names])
    print(f"{len(names)} reaches in both tables; the fixed member is member {fixed} (best on all of {args.first.name})")
    print("| subject | reaches | oracle, first | oracle, second | oracle, both | fixed member, first / second "
          "| chosen per recording on one, tried on the other | P(member grasps again) |")
    print("|---|---|---|---|---|---|---|---|")
    for subject in [*sorted(set(subjects)), "all"]:
        m = subjects == subject if subject != "all" else np.ones(len(names), bool)
        again = (a[m] & b[m]).sum() / max(a[m].sum(), 1)
        both_ways = [chosen_elsewhere(x[m], y[m], rate, fixed).mean() for x, y in ((a, b), (b, a))]
        elsewhere = float(np.mean(both_ways))
        print(f"| {subject} | {m.sum()} | {a[m].any(1).mean():.1%} | {b[m].any(1).mean():.1%} "
              f"| {(a[m].any(1) & b[m].any(1)).mean():.1%} | {a[m, fixed].mean():.1%} / {b[m, fixed].mean():.1%} "
              f"| {elsewhere:.1%} | {again:.1%} (any member: {b[m].mean():.1%}) |")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
