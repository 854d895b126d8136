"""A palm-camera student of every seed of a daily-objects study, measured on each target item beside its teacher.

    prosthetic-grasp experiment daily-objects --seeds 3 --checkpoint best --set obs_extra=object_size \
        --set demonstrator=object --workers 2 --out runs/daily-size
    python scripts/object_students.py runs/daily-size --checkpoint best --item-episodes 100 --workers 2 \
        --out runs/object-students

The teacher of seed S is the study's trial STUDY/trials/daily-seedS (its `--checkpoint` policy: it may see the
item's size). For each seed:
- `prosthetic-grasp distill TEACHER --checkpoint C --seed S --out OUT/student-S`: a student that sees only O6 (the
  palm camera and the hand's own sensing, no size), distil's other settings as given after the known flags;
- on each target item (solvability.TARGET_ITEMS, or `--items`), `--item-episodes` each on the same seeds, into
  OUT/seed-S/<part>/objects.json: the teacher, with the paper's and the `object` expert beside it, in its own state
  world under success "lift" and "hold"; the student alone under "lift", "hold" and "lift" with
  `--randomization camera`;
- with `--grid`, the student on the robustness grid (OUT/seed-S/student-grid/robustness.json; the teacher's is the
  study's own).
A finished part is skipped and a killed distillation resumes, so the script can be run again until done.
OUT/summary.json and OUT/summary.md: per item and part, each seed, the median and the pooled 95 % Wilson interval.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.studies.daily_objects import EVALUATION_SEED, SETTING, item_counts
from prosthetic_grasp.experiments.studies.robustness import run_per_object, run_robustness
from prosthetic_grasp.experiments.studies.solvability import TARGET_ITEMS
from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval
from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

PARTS: dict[str, tuple[str, dict[str, str]]] = {
    "teacher-lift": ("teacher", {"success": "lift"}),
    "teacher-hold": ("teacher", {"success": "hold"}),
    "student-lift": ("student", {"success": "lift"}),
    "student-hold": ("student", {"success": "hold"}),
    "student-camera": ("student", {"success": "lift", "randomization": "camera"}),
}
"""Each part: whose policy, and the options on top of its own world (every part on the target items)."""


def teachers(study: Path) -> dict[int, Path]:
    """The study's trained seeds: seed -> trial directory."""
    found = {}
    for trial in sorted((study / "trials").glob(f"{SETTING}-seed*")):
        if (trial / "config.json").is_file():
            found[int(trial.name.rsplit("seed", 1)[1])] = trial
    return found


def distil(teacher: Path, checkpoint: str, seed: int, student: Path, distill_args: list[str]) -> None:
    """`prosthetic-grasp distill` of one teacher into `student` (skipped when its policy.pt is there)."""
    if (student / "policy.pt").is_file():
        return
    cli = [sys.executable, "-m", "prosthetic_grasp.cli", "distill", str(teacher), "--checkpoint", checkpoint,
           "--seed", str(seed), "--out", str(student), "--no-progress", *distill_args]  # fmt: skip
    student.parent.mkdir(parents=True, exist_ok=True)
    with open(student.parent / f"{student.name}.log", "a") as log:
        if subprocess.call(cli, stdout=log, stderr=subprocess.STDOUT):
            raise SystemExit(f"distill of {teacher} failed; see {log.name}")


def measure(where: Path, run: Path, checkpoint: str, extra: dict[str, str], items: list[str], episodes: int,
            workers: int, scripted: bool) -> None:  # fmt: skip
    """One part: the run's policy on each of `items`, the options `extra` on top of its world."""
    if (where / "objects.json").exists():
        return
    policy = load_run_policy(run, checkpoint)
    options: EnvOptions = policy.env_options.for_run(objects=",".join(items), **extra)
    run_per_object(where, policy, options, episodes, EVALUATION_SEED, workers, policy_key="part", progress=False,
                   baselines=scripted)  # fmt: skip


def summary(out: Path, seeds: list[int]) -> dict[str, Any]:
    """Per part and item: each seed's rate, the median and the pooled interval; the scripted policies from the
    first seed's teacher parts."""
    table: dict[str, dict[str, Any]] = {}
    for part in PARTS:
        for seed in seeds:
            path = out / f"seed-{seed}" / part / "objects.json"
            rows = json.loads(path.read_text()) if path.exists() else []
            for policy in dict.fromkeys(r["policy"] for r in rows):
                if policy != "trained" and seed != seeds[0]:
                    continue  # the scripted policies play the same episodes in every seed
                who = part if policy == "trained" else f"{policy}-{part.split('-')[1]}"
                for item, (k, n) in item_counts(rows, policy).items():
                    table.setdefault(who, {}).setdefault(item, []).append((seed, k, n))
    result: dict[str, Any] = {}
    for who, items in table.items():
        result[who] = {}
        for item, runs in items.items():
            k, n = sum(r[1] for r in runs), sum(r[2] for r in runs)
            result[who][item] = {"by_seed": {s: ks / ns for s, ks, ns in runs},
                                 "median": statistics.median(ks / ns for _, ks, ns in runs),
                                 "pooled": {"rate": k / n, "ci95": list(wilson_interval(k, n)), "n": n}}  # fmt: skip
    return result


def markdown(result: dict[str, Any], items: list[str]) -> str:
    """One row per item, one column per policy and part: the median over seeds, with the pooled interval."""
    scripted = sorted((c for c in result if c not in PARTS), key=lambda c: (c.rsplit("-", 1)[0], c.endswith("hold")))
    columns = [*scripted, *(c for c in PARTS if c in result)]  # e.g. "object expert-hold", then "teacher-lift"
    names = [("paper's " if c.startswith("expert-") else "") + ", ".join(c.rsplit("-", 1)) for c in columns]
    lines = ["| item | " + " | ".join(names) + " |", "|---|" + "---|" * len(columns)]
    for item in items:
        cells = []
        for c in columns:
            e = result[c].get(item)
            lo, hi = e["pooled"]["ci95"] if e else (0, 0)
            cells.append(f"{100 * e['median']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]" if e else "-")
        lines.append(f"| {item} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("study", type=Path, help="a daily-objects experiment folder (its trials/ hold the teachers)")
    p.add_argument("--checkpoint", default="best", help="the teachers' policy: final or best (default best)")
    p.add_argument("--item-episodes", type=int, default=100, help="episodes per item and part (default 100)")
    p.add_argument("--workers", type=int, default=1, help="items measured at once, in processes")
    p.add_argument("--items", default=",".join(TARGET_ITEMS), help="comma-separated items (default: the targets)")
    p.add_argument("--grid", action="store_true", help="also the student on the robustness grid")
    p.add_argument("--out", type=Path, required=True, help="the students' folder")
    args, distill_args = p.parse_known_args()
    found = teachers(args.study)
    if not found:
        print(f"{args.study}: no trained trial {SETTING}-seedS in trials/; give a daily-objects folder",
              file=sys.stderr)
        return 2
    items = [i.strip() for i in args.items.split(",") if i.strip()]
    for seed, teacher in found.items():
        student = args.out / f"student-{seed}"
        distil(teacher, args.checkpoint, seed, student, ["--torch-threads", "1", *distill_args])
        for part, (who, extra) in PARTS.items():
            run, checkpoint = (teacher, args.checkpoint) if who == "teacher" else (student, "final")
            measure(args.out / f"seed-{seed}" / part, run, checkpoint, extra, items, args.item_episodes, args.workers,
                    scripted=who == "teacher")  # fmt: skip
        if args.grid and not (args.out / f"seed-{seed}" / "student-grid" / "robustness.json").exists():
            policy = load_run_policy(student, "final")
            run_robustness(args.out / f"seed-{seed}" / "student-grid", policy, policy.env_options.for_run(objects=""),
                           30, EVALUATION_SEED, workers=args.workers, policy_key="student", progress=False)  # fmt: skip
        print(f"seed {seed}: done", flush=True)
    result = summary(args.out, sorted(found))
    atomic_write_text(args.out / "summary.json", json.dumps(result, indent=1))
    atomic_write_text(args.out / "summary.md", markdown(result, items))
    print(markdown(result, items))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
