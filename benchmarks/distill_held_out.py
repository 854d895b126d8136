"""A palm-camera student against its teacher on every reach of held-out subjects (the leave-one-subject-out protocol).

    python benchmarks/distill_held_out.py --teacher runs/human-loso/trials/holdout-01-seed0 \\
        --student runs/student-holdout-01 --subjects 01 [--out result.json]

Each policy runs once on each reach of the subjects, at the reach's grasp-point seed (the episodes of
`experiment human-loso` and `solvable`), the student in O6 and the teacher in its state set, the teacher
run again here beside the student. Prints success with 95 % Wilson intervals and the failures by kind.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import torch

from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.studies.human_loso import held_out_episodes
from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval
from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

sys.path.insert(0, str(Path(__file__).parent))
from machine import describe_machine  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--teacher", required=True, help="the teacher's run directory (trained on other subjects)")
    p.add_argument("--student", required=True, help="the student's run directory (distilled on those subjects)")
    p.add_argument("--subjects", required=True, help="held-out subjects, e.g. 01")
    p.add_argument("--checkpoint", default="final", help="final or best (both runs)")
    p.add_argument("--out", default=None, help="also write the result as JSON here")
    args = p.parse_args()
    torch.set_num_threads(1)
    result = {"subjects": args.subjects, "teacher": args.teacher, "student": args.student}
    for name in ("teacher", "student"):
        policy = load_run_policy(getattr(args, name), args.checkpoint)
        trained_on = policy.env_options.subjects
        if any(s in trained_on.split(",") for s in args.subjects.split(",")):
            print(f"the {name} was trained on subject(s) {trained_on}: not held out", file=sys.stderr)
            return 2
        rows = held_out_episodes(policy, policy.env_options, args.subjects)
        wins = sum(r["success"] for r in rows)
        low, high = wilson_interval(wins, len(rows))
        result[f"{name}_success"] = wins / len(rows)
        result[f"{name}_ci95"] = [low, high]
        result[f"{name}_outcomes"] = dict(Counter(r["outcome"] for r in rows))
        result["episodes"] = len(rows)
    print(f"machine: {describe_machine()}")
    print("command: python benchmarks/distill_held_out.py " + " ".join(sys.argv[1:]))
    for name in ("teacher", "student"):
        low, high = result[f"{name}_ci95"]
        print(f"{name:8s} on subject(s) {args.subjects}: {result[f'{name}_success']:.1%} [{low:.1%}, {high:.1%}] of "
              f"{result['episodes']} reaches; {result[f'{name}_outcomes']}")  # fmt: skip
    print(f"student / teacher: {result['student_success'] / max(result['teacher_success'], 1e-9):.2f}")
    if args.out:
        atomic_write_text(Path(args.out), json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
