"""A palm-camera student of every fold of a human-loso study, each tested on the subject its fold held out.

    python scripts/distill_study.py runs/loso-prosthesis-foldrule --seed 1 --workers 2 --out runs/students-foldrule

For each fold, the teacher is the fold's trial of `--seed` (the lowest seed that kept its policy.pt where that one
did not: a teacher is chosen without looking at held-out results). `prosthetic-grasp distill TEACHER` writes the
student into OUT/fold-<subject>, and `benchmarks/distill_held_out.py` then runs teacher and student once on every
reach of the held-out subject into OUT/heldout-<subject>.json. A fold whose JSON exists is skipped and a killed
distillation resumes, so the script can be run again until every fold is done. Score the students together with
`prosthetic-grasp benchmark OUT --tasks Prosthesis-Camera-v1` (a folder of runs: each subject by its fold's
student).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from prosthetic_grasp.experiments.studies.human_loso import FOLD_PREFIX

ROOT = Path(__file__).resolve().parents[1]


def teachers(study: Path, seed: int) -> dict[str, Path]:
    """Each fold's teacher: its trial of `seed`, else its lowest seed with a policy.pt."""
    folds: dict[str, list[Path]] = {}
    for trial in sorted((study / "trials").glob(f"{FOLD_PREFIX}*-seed*")):
        if (trial / "policy.pt").is_file():
            subject = trial.name.removeprefix(FOLD_PREFIX).split("-seed")[0]
            folds.setdefault(subject, []).append(trial)
    chosen = {}
    for subject, trials in folds.items():
        wanted = [t for t in trials if t.name.endswith(f"-seed{seed}")]
        chosen[subject] = wanted[0] if wanted else min(trials, key=lambda t: int(t.name.rsplit("seed", 1)[1]))
    return chosen


def one_fold(subject: str, teacher: Path, out: Path, distill_args: list[str]) -> str:
    """Distil and test one fold (skipped if its result exists); returns a line for the log."""
    student, result = out / f"fold-{subject}", out / f"heldout-{subject}.json"
    if result.exists():
        return f"fold {subject}: done before"
    cli = [sys.executable, "-m", "prosthetic_grasp.cli"]
    with open(out / f"fold-{subject}.log", "a") as log:
        if not (student / "policy.pt").is_file():
            resume = ["--out", str(student)]
            code = subprocess.call([*cli, "distill", str(teacher), *resume, "--no-progress", *distill_args],
                                   stdout=log, stderr=subprocess.STDOUT)  # fmt: skip
            if code:
                return f"fold {subject}: distill failed (exit {code}; {log.name})"
        code = subprocess.call([sys.executable, str(ROOT / "benchmarks" / "distill_held_out.py"), "--teacher",
                                str(teacher), "--student", str(student), "--subjects", subject, "--out", str(result)],
                               stdout=log, stderr=subprocess.STDOUT)  # fmt: skip
    if code:
        return f"fold {subject}: held-out test failed (exit {code})"
    r = json.loads(result.read_text())
    return f"fold {subject}: teacher {r['teacher_success']:.1%}, student {r['student_success']:.1%} of {r['episodes']}"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("study", type=Path, help="a human-loso experiment folder (its trials/ hold the teachers)")
    p.add_argument("--seed", type=int, default=0, help="the seed whose fold policies teach (default 0)")
    p.add_argument("--workers", type=int, default=1, help="folds at once (each distils on one thread)")
    p.add_argument("--out", type=Path, required=True, help="the students' folder")
    args, distill_args = p.parse_known_args()
    if not (args.study / "trials").is_dir():
        print(f"{args.study} has no trials/: give a human-loso experiment folder", file=sys.stderr)
        return 2
    found = teachers(args.study, args.seed)
    if not found:
        print(f"{args.study}: no trial kept its policy.pt; nothing to distil", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    distill_args = ["--torch-threads", "1", *distill_args]
    with ThreadPoolExecutor(args.workers) as pool:
        jobs = [pool.submit(one_fold, s, t, args.out, distill_args) for s, t in sorted(found.items())]
        for job in jobs:
            print(job.result(), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
