"""Figures that docs/results.md computes from per-episode data files: pooled success rates with their 95 % Wilson
intervals, written beside the data they come from (`derived.json` in each study's folder under docs/data), so
every number in a table of the docs is found in a data file (scripts/check_doc_numbers.py).

    python scripts/derived_figures.py          # rewrite every derived.json
    python scripts/derived_figures.py --check  # exit 1 if one would change
"""

from __future__ import annotations

import csv
import json
import statistics
import sys
from pathlib import Path

from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval
from prosthetic_grasp.expert.scripted_expert import EXPERT_PRESETS, member_index

DATA = Path(__file__).resolve().parents[1] / "docs" / "data"
REACH = member_index(EXPERT_PRESETS["reach"])  # the `reach` rule's column in a solvable table's successes


def rate(successes: list[int], note: str) -> dict:
    """A pooled rate: successes, episodes, rate and its 95 % Wilson interval, in % to one decimal as well."""
    k, n = sum(successes), len(successes)
    low, high = wilson_interval(k, n)
    return {"note": note, "successes": k, "episodes": n, "rate": k / n, "ci95": [low, high],
            "percent": [round(100 * k / n, 1), round(100 * low, 1), round(100 * high, 1)]}  # fmt: skip


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def solvable_table(path: Path) -> dict[str, dict]:
    """The paper's expert, the `reach` rule and the oracle (any of the 48 members) on every reach of a table."""
    rows = _rows(path)
    return {
        "paper_expert": rate([r["expert_success"] == "True" for r in rows], f"{path.name}: expert_success"),
        "reach_rule": rate([r["successes"][REACH] == "1" for r in rows], f"{path.name}: member {REACH} (reach)"),
        "oracle": rate([r["solvable"] == "True" for r in rows], f"{path.name}: solvable"),
    }


def held_out_tests(trials: Path, file: str = "held_out.csv") -> dict:
    """Every held-out test of a human-loso study's trials, pooled."""
    rows = [r for t in sorted(trials.iterdir()) if (t / file).exists() for r in _rows(t / file)]
    return rate([int(r["success"]) for r in rows], f"{trials.parent.name}/trials/*/{file}, pooled")


def distill_held_out(folder: Path, pattern: str) -> dict[str, dict]:
    """Teacher and student over every held-out reach of the distill_held_out.py files matching `pattern`."""
    out: dict[str, list[int]] = {"teacher": [], "student": []}
    for path in sorted(folder.glob(pattern)):
        result = json.loads(path.read_text())
        for who in out:
            k = result[f"{who}_outcomes"].get("success", 0)
            out[who] += [1] * k + [0] * (result["episodes"] - k)
    return {who: rate(v, f"{pattern}: {who}_outcomes, pooled") for who, v in out.items()}


def trial_minutes(files: list[Path], note: str) -> dict:
    """Wall-clock minutes of each run (its metrics.csv's last `wall_time_s`): how many, min, median and max."""
    minutes = sorted(float(_rows(f)[-1]["wall_time_s"]) / 60 for f in files)
    median = statistics.median(minutes)
    return {"note": note, "runs": len(minutes),
            "minutes": [round(minutes[0], 1), round(median, 1), round(minutes[-1], 1)]}  # fmt: skip


def figures() -> dict[Path, dict]:
    """{derived.json path: its figures}."""
    reaches = DATA / "human-reaches"
    return {
        reaches / "derived.json": {
            "default real-reach world (solvable_reaches.csv)": solvable_table(reaches / "solvable_reaches.csv"),
            "human preset, left one subject out (human-loso-residual)":
                held_out_tests(DATA / "human-loso-residual" / "trials"),
        },
        DATA / "distill" / "derived.json": {
            "prosthesis world, held-out subjects": distill_held_out(DATA / "distill", "heldout-prosthesis-*.json"),
            "distillation minutes, prosthesis teachers": trial_minutes(
                sorted((DATA / "distill").glob("prosthesis-*-metrics.csv")), "prosthesis-*-metrics.csv"),
        },
        DATA / "human-loso-prosthesis" / "derived.json": {
            "trial minutes": trial_minutes(sorted((DATA / "human-loso-prosthesis" / "trials").glob("*/metrics.csv")),
                                           "trials/*/metrics.csv"),
        },
        DATA / "fast-confirm" / "derived.json": {
            "run minutes, fast@3": trial_minutes(sorted((DATA / "fast-confirm").glob("fast-confirm30-*-metrics.csv")),
                                                 "fast-confirm30-seed5*-metrics.csv"),
        },
        DATA / "fig4b" / "derived.json": {
            "trial minutes, 0 < beta < 1": trial_minutes(
                sorted((DATA / "fig4b" / "trials").glob("beta_0.*.csv")), "trials/beta_0.*-seed*.csv"),
        },
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    check = "--check" in (sys.argv[1:] if argv is None else argv)
    stale = []
    for path, values in figures().items():
        text = json.dumps({"written_by": "python scripts/derived_figures.py", **values}, indent=1) + "\n"
        if check:
            if not path.exists() or path.read_text() != text:
                stale.append(path)
        else:
            path.write_text(text)
            print(f"wrote {path.relative_to(DATA.parents[1])}")
    for path in stale:
        print(f"{path.relative_to(DATA.parents[1])} is stale: run python scripts/derived_figures.py")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
