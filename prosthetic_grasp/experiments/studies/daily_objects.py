"""Daily objects over seeds (`prosthetic-grasp experiment daily-objects`): the generalist of `--preset daily`.

Each seed trains the preset (with the request's `--set` on top: the recipes of docs/results.md are such
settings), then its final policy, or with `--checkpoint best` the one its own tests chose, is measured three
ways in the worker that trained it, into TRIAL/evaluation-<checkpoint>/:

- objects.json: every item of the run's `objects`, OBJECT_EPISODES each, beside the paper's expert, the object
  expert and (for a residual) the expert it corrects (`evaluate --per-object`);
- cylinder.json: the paper's cylinder alone, CYLINDER_EPISODES fresh episodes (`evaluate --objects ""`);
- robustness.json: the robustness grid on the cylinder, GRID_EPISODES a cell (`evaluate --robustness`).

The report (daily.json, daily.md) gives per item the scripted policies, the learned median over seeds, each
seed and the pooled 95 % Wilson interval; the cylinder per seed; the grid's cells of levels 1-2 below 90 %.
Where OUT/solvable_objects.csv holds the `solvable --objects` table of the same world, an oracle column too.
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.studies.study import Plan, StudyReport
from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval
from prosthetic_grasp.experiments.studies.sweeps import Trial, trial_dir
from prosthetic_grasp.experiments.training.run_dir import POLICY_FILES

NAME = "daily-objects"
DEFAULT_BASE: dict[str, Any] = {"preset": "daily"}
SETTING = "daily"  # the one setting; its trials are daily-seed0, daily-seed1, ...
CHECKPOINTS: tuple[str, ...] = tuple(POLICY_FILES)  # the policy measured: the last, or the one its tests chose
OBJECT_EPISODES = 30  # episodes per item, the same seeds for every item and policy
CYLINDER_EPISODES = 100  # fresh episodes on the paper's cylinder
GRID_EPISODES = 30  # episodes per robustness cell and policy
EVALUATION_SEED = 50_000_000  # the first episode's seed: `evaluate`'s default, fresh for every run
SCRIPTED: tuple[str, ...] = ("expert", "object expert", "reach expert")
"""The scripted policies of objects.json, in the table's order: the paper's expert first."""
ORACLE_TABLE = "solvable_objects.csv"
TARGET = 0.9  # the success an item or a grid cell of levels 1-2 is held to


class DailyObjectsError(ValueError):
    """A daily-objects request that cannot run."""


def evaluation_dir(out: Path, trial: Trial, checkpoint: str) -> Path:
    """Where a trial's measurements of one checkpoint lie."""
    return trial_dir(out, trial) / f"evaluation-{checkpoint}"


@dataclass(frozen=True)
class ObjectEvaluation:
    """The study's step after training (sweeps.AfterTraining): a seed's policy on each item, on the cylinder
    and over the robustness grid (`families`, comma-separated; None: every family that applies). Each part is
    skipped when its file is there, so a stopped step resumes."""

    checkpoint: str = "final"
    object_episodes: int = OBJECT_EPISODES
    cylinder_episodes: int = CYLINDER_EPISODES
    grid_episodes: int = GRID_EPISODES
    families: str | None = None
    FILES = ("objects.json", "cylinder.json", "robustness.json")

    def __post_init__(self) -> None:
        if self.checkpoint not in CHECKPOINTS:
            raise DailyObjectsError(f"unknown checkpoint {self.checkpoint!r} for daily-objects; choose "
                                    f"{' or '.join(CHECKPOINTS)}")  # fmt: skip

    def is_done(self, out: Path, trial: Trial) -> bool:
        where = evaluation_dir(out, trial, self.checkpoint)
        return all((where / name).exists() for name in self.FILES)

    def __call__(self, out: Path, trial: Trial, base: dict[str, Any]) -> dict[str, Any]:
        return {"cylinder_success": self.measure(trial_dir(out, trial), evaluation_dir(out, trial, self.checkpoint))}

    def measure(self, run_dir: Path, where: Path) -> float:
        """The three measurements of a trained run's checkpoint into `where`; returns the cylinder's success."""
        from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
        from prosthetic_grasp.experiments.rollout import run_episodes
        from prosthetic_grasp.experiments.studies.robustness import run_per_object, run_robustness
        from prosthetic_grasp.experiments.training.trained_policy import load_run_policy, run_policy_file

        policy = load_run_policy(run_dir, self.checkpoint)
        options, key = policy.env_options, self.checkpoint  # each checkpoint's cell caches lie in its own `where`
        where.mkdir(parents=True, exist_ok=True)
        if not (where / "objects.json").exists():
            run_per_object(where, policy, options, self.object_episodes, EVALUATION_SEED, policy_key=key,
                           progress=False)  # fmt: skip
        cylinder = options.for_run(objects="")
        if not (where / "cylinder.json").exists():
            env = ProstheticGraspEnv(cylinder)
            summary = run_episodes(env, policy, self.cylinder_episodes, EVALUATION_SEED, progress=False)
            env.close()
            result = {"success_rate": summary.success_rate, "mean_return": round(summary.mean_return, 2),
                      "episodes": self.cylinder_episodes, "transport": cylinder.transport,
                      "policy": run_policy_file(run_dir, self.checkpoint).name}  # fmt: skip
            atomic_write_text(where / "cylinder.json", json.dumps(result, indent=1))
        if not (where / "robustness.json").exists():
            run_robustness(where, policy, cylinder, self.grid_episodes, EVALUATION_SEED, self.families,
                           policy_key=key, progress=False)  # fmt: skip
        return float(json.loads((where / "cylinder.json").read_text())["success_rate"])


def item_counts(rows: Sequence[dict[str, Any]], policy: str) -> dict[str, tuple[int, int]]:
    """item -> (successes, episodes) of `policy` in the rows of one objects.json."""
    return {r["label"]: (round(r["success_rate"] * r["episodes"]), r["episodes"]) for r in rows
            if r["policy"] == policy}  # fmt: skip


def item_oracle(path: Path) -> dict[str, float]:
    """Each item's oracle (the best member of the expert family per episode) from a `solvable --objects` table;
    none where the file is missing."""
    from prosthetic_grasp.experiments.studies.solvability import member_success, read_table

    if not path.exists():
        return {}
    table = read_table(path)
    matrix = member_success(table)
    return {item: float(matrix[np.array([r["object"] == item for r in table])].max(1).mean())
            for item in dict.fromkeys(r["object"] for r in table)}  # fmt: skip


def _read(path: Path) -> Any:
    return json.loads(path.read_text()) if path.exists() else None


def daily_summary(out: Path, trials: Sequence[Trial], checkpoint: str) -> dict[str, Any]:
    """Per item the scripted policies, the learned rate of each evaluated seed, their median and the pooled 95 %
    Wilson interval; the cylinder per seed; per grid cell the paper's expert and the learned seeds."""
    objects = {t.seed: rows for t in trials if (rows := _read(evaluation_dir(out, t, checkpoint) / "objects.json"))}
    cylinder = {t.seed: r for t in trials if (r := _read(evaluation_dir(out, t, checkpoint) / "cylinder.json"))}
    grids = {t.seed: g for t in trials if (g := _read(evaluation_dir(out, t, checkpoint) / "robustness.json"))}
    oracle = item_oracle(out / ORACLE_TABLE)
    scripted = {}  # each scripted policy from the first seed that measured it (the same episodes in every seed)
    for policy in SCRIPTED:
        if found := next((c for c in (item_counts(rows, policy) for rows in objects.values()) if c), None):
            scripted[policy] = found
    learned = {seed: item_counts(rows, "trained") for seed, rows in objects.items()}
    items: dict[str, Any] = {}
    for item in dict.fromkeys(i for counts in learned.values() for i in counts):
        seeds = {s: c[item] for s, c in learned.items() if item in c}
        k, n = sum(v[0] for v in seeds.values()), sum(v[1] for v in seeds.values())
        items[item] = {
            "scripted": {p: c[item][0] / c[item][1] for p, c in scripted.items() if item in c},
            "oracle": oracle.get(item),
            "learned_by_seed": {s: v[0] / v[1] for s, v in seeds.items()},
            "learned_median": statistics.median(v[0] / v[1] for v in seeds.values()),
            "learned_pooled": {"rate": k / n, "ci95": list(wilson_interval(k, n)), "n": n},
        }
    cells: list[dict[str, Any]] = []
    for row in next(iter(grids.values()), []):
        if row["policy"] != "expert":
            continue
        at = (row["family"], row["level"])
        each = {s: next(r["success_rate"] for r in g if (r["family"], r["level"]) == at and r["policy"] == "trained")
                for s, g in grids.items()}  # fmt: skip
        cells.append({"family": row["family"], "level": row["level"], "label": row["label"],
                      "expert": row["success_rate"], "learned_by_seed": each,
                      "learned_median": statistics.median(each.values())})  # fmt: skip
    misses = [f"{c['family']} {c['label']}" for c in cells if c["level"] in (1, 2) and c["learned_median"] < TARGET]
    medians = [e["learned_median"] for e in items.values()]
    targets = [i for i, e in items.items() if e["oracle"] is not None and e["oracle"] >= TARGET]
    return {
        "checkpoint": checkpoint,
        "seeds_evaluated": sorted(objects),
        "items": items,
        "mean_of_medians": float(np.mean(medians)) if medians else None,
        "items_at_target": sum(items[i]["learned_median"] >= TARGET for i in targets),
        "items_the_oracle_holds_at_target": len(targets),
        "cylinder": {s: r["success_rate"] for s, r in sorted(cylinder.items())},
        "cylinder_episodes": sorted({r["episodes"] for r in cylinder.values()}),
        "grid": cells,
        "grid_misses": misses,
    }


def _pct(rate: float | None) -> str:
    return "-" if rate is None else f"{100 * rate:.0f} %"


def markdown_report(summary: dict[str, Any]) -> str:
    """The per-item table, the cylinder line and the grid table of a `daily_summary`."""
    items = summary["items"]
    scripted = list(dict.fromkeys(p for e in items.values() for p in e["scripted"]))
    oracle = any(e["oracle"] is not None for e in items.values())
    header = ["item", *(["oracle"] if oracle else []), *scripted, "learned (median; seeds; pooled 95 %)"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for item, e in items.items():
        lo, hi = e["learned_pooled"]["ci95"]
        seeds = " ".join(_pct(v) for v in e["learned_by_seed"].values())
        cells = [item, *([_pct(e["oracle"])] if oracle else []), *(_pct(e["scripted"].get(p)) for p in scripted),
                 f"**{_pct(e['learned_median'])}**; {seeds}; [{100 * lo:.0f}, {100 * hi:.0f}]"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    if summary["mean_of_medians"] is not None:
        line = f"Mean of the medians over {len(items)} items: {100 * summary['mean_of_medians']:.1f} %"
        if oracle:
            line += (f"; at >= 90 % on {summary['items_at_target']} of the "
                     f"{summary['items_the_oracle_holds_at_target']} items the oracle grasps at >= 90 %")  # fmt: skip
        lines.append(line + ".")
    if summary["cylinder"]:
        episodes = " or ".join(map(str, summary["cylinder_episodes"]))
        lines.append(f"\nThe paper's cylinder, {episodes} fresh episodes: "
                     + ", ".join(f"seed {s} {_pct(r)}" for s, r in summary["cylinder"].items()) + ".")  # fmt: skip
    if summary["grid"]:
        lines += ["", "| family | level | paper's expert | learned (median; seeds) |", "|---|---|---|---|"]
        for c in summary["grid"]:
            seeds = " ".join(_pct(v) for v in c["learned_by_seed"].values())
            lines.append(f"| {c['family']} | {c['label']} | {_pct(c['expert'])} | "
                         f"**{_pct(c['learned_median'])}**; {seeds} |")  # fmt: skip
        misses = summary["grid_misses"]
        lines.append(f"\nCells of levels 1-2 below 90 %: {len(misses)}" + (f" ({', '.join(misses)})" if misses else ""))
    return "\n".join(lines) + "\n"


@dataclass
class DailyObjects:
    """The study as the `experiment` command runs it (study.Study): the daily preset over seeds, each measured on
    the catalogue, the cylinder and the grid after training (`measured`: the sizes; its checkpoint is the
    request's), and the report (daily.json, daily.md)."""

    measured: ObjectEvaluation = ObjectEvaluation()
    name: str = NAME

    def plan(self, seeds: int, base: dict[str, Any], checkpoint: str) -> Plan:
        spec_base = {**DEFAULT_BASE, **base}
        trials = [Trial(SETTING, (), seed) for seed in range(seeds)]
        return Plan(trials, spec_base, spec_base, replace(self.measured, checkpoint=checkpoint))

    def prepare(self, out: Path, plan: Plan, sources: Sequence[Path], workers: int, progress: bool) -> StudyReport:
        return StudyReport()

    def settle(self, out: Path, plan: Plan) -> Plan:
        return plan

    def report(self, out: Path, plan: Plan) -> StudyReport:
        assert isinstance(plan.after, ObjectEvaluation)
        summary = daily_summary(out, plan.trials, plan.after.checkpoint)
        if not summary["seeds_evaluated"]:
            return StudyReport(summary=summary)
        stem = "daily" if plan.after.checkpoint == "final" else f"daily_{plan.after.checkpoint}"
        files = [out / f"{stem}.json", out / f"{stem}.md"]
        atomic_write_text(files[0], json.dumps(summary, indent=1))
        atomic_write_text(files[1], markdown_report(summary))
        line = f"{len(summary['items'])} items over seed(s) {', '.join(map(str, summary['seeds_evaluated']))}"
        if summary["mean_of_medians"] is not None:
            line += f": mean of medians {100 * summary['mean_of_medians']:.1f} %"
        return StudyReport(summary=summary, files=files, headline=line)
