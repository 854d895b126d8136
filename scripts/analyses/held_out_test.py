"""A `train` run's held-out test as `experiment human-loso` runs it: its final and best policies once on every
reach of one subject, at the reaches' grasp-point seeds, into RUN/held_out.csv and RUN/held_out_best.csv.

    python scripts/analyses/held_out_test.py RUN SUBJECT SEED

SEED is the run's own (recorded in the rows, as a fold's trial records it). Used for the fold-05 probes of
docs/data/fold-05-probe/: a fold trained by hand with `train --subjects ...` is then a trial a study can reuse.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from prosthetic_grasp.experiments.atomic_files import atomic_write_csv
from prosthetic_grasp.experiments.studies.human_loso import HELD_OUT_FIELDS, held_out_episodes
from prosthetic_grasp.experiments.training.trained_policy import load_run_policy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("subject", help="the held-out subject, e.g. 05")
    parser.add_argument("seed", type=int, help="the run's seed, recorded in each row")
    args = parser.parse_args()
    for checkpoint, name in (("final", "held_out.csv"), ("best", "held_out_best.csv")):
        policy = load_run_policy(args.run, checkpoint)
        rows = held_out_episodes(policy, policy.env_options, args.subject, args.seed)
        atomic_write_csv(args.run / name, rows, HELD_OUT_FIELDS)
        failed = ", ".join(f"{r['reach']} ({r['outcome']})" for r in rows if not r["success"]) or "none"
        print(f"{args.run.name} {checkpoint}: {sum(r['success'] for r in rows)} / {len(rows)}; failed: {failed}")


if __name__ == "__main__":
    main()
