"""Leave one subject out on recorded reaches (`prosthetic-grasp experiment human-loso`).

One fold per subject: train on the other subjects' reaches, then test the final policy (or, with
`--checkpoint best`, the checkpoint the fold's own tests on its training subjects chose) once on every reach of
the held-out subject. The test of reach i (i counted over all the study's reaches) uses the grasp point of seed
GRASP_POINT_SEED + i, the one at which the expert family is tried on that reach (`OUT/oracle/<subject>.csv`),
so the learned policy, the fixed expert (the family member that filled D') and the oracle (the best member)
are compared reach by reach. Nothing a fold trains or selects on comes from its held-out subject. The study's
world, its subjects and those tables are loso_oracle.py's; this module makes the folds, tests and reports them.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.atomic_files import atomic_write_csv, atomic_write_text
from prosthetic_grasp.experiments.rollout import OUTCOMES, Policy, scored_episode
from prosthetic_grasp.experiments.studies.loso_oracle import (
    FOLD_RULE,
    NAME,
    LosoError,
    best_member,
    build_oracle,
    expert_member,
    fold_rules,
    oracle_dir,
    oracle_reaches,
    reach_seeds,
    study_options,
    study_subjects,
    take_oracle_tables,
)
from prosthetic_grasp.experiments.studies.solvability import FAMILY, reach_env, read_table
from prosthetic_grasp.experiments.studies.study import Plan, StudyReport
from prosthetic_grasp.experiments.studies.sweep_statistics import difference_interval, wilson_interval
from prosthetic_grasp.experiments.studies.sweeps import Trial, trial_config, trial_dir
from prosthetic_grasp.experiments.training.run_dir import POLICY_FILES

DEFAULT_BASE: dict[str, Any] = {"preset": "human"}
"""A fold's training settings unless the request says otherwise: the real-reach recipe."""

HELD_OUT_FIELDS = ("reach", "subject", "seed", "success", "outcome", "return")
TEST_CHECKPOINTS: tuple[str, ...] = tuple(POLICY_FILES)
"""Which policy of a trial the held-out test runs: the last, or the one its own tests chose (best_policy.pt)."""
FOLD_PREFIX = "holdout-"  # a fold's setting: holdout-<the subject it leaves out>
COLUMNS: tuple[str, ...] = ("learned", "learned_solvable", "expert", "expert_solvable", "fold_rule", "paper_expert",
                            "oracle")  # fmt: skip
"""The rates of each held-out subject that the report averages over folds and tabulates, in the table's order."""
FAILURES = OUTCOMES[1:]


def make_trials(subjects: Sequence[str], seeds: int, experts: Mapping[str, str] | None = None) -> list[Trial]:
    """One trial per held-out subject and seed, seed by seed: it trains on every other subject (with the expert
    `experts` names for that subject's fold, if given)."""
    def overrides(held: str) -> tuple[tuple[str, Any], ...]:
        expert = (("expert", experts[held]),) if experts else ()
        return (("subjects", ",".join(s for s in subjects if s != held)), *expert)

    return [Trial(f"{FOLD_PREFIX}{held}", overrides(held), seed) for seed in range(seeds) for held in subjects]


def held_out_subject(trial: Trial) -> str:
    """The subject a fold's trial leaves out (and is tested on)."""
    return trial.setting.removeprefix(FOLD_PREFIX)


@dataclass(frozen=True)
class HeldOutTest:
    """The study's step after training (sweeps.AfterTraining): the fold's final policy, or its best checkpoint,
    once on every reach of its held-out subject, into `file` in the trial's directory."""

    checkpoint: str = "final"

    def __post_init__(self) -> None:
        if self.checkpoint not in TEST_CHECKPOINTS:
            raise LosoError(f"unknown checkpoint {self.checkpoint!r} for the held-out test; choose "
                            f"{' or '.join(TEST_CHECKPOINTS)}")  # fmt: skip

    @property
    def file(self) -> str:
        """held_out.csv for the final policy, held_out_<checkpoint>.csv for another."""
        return "held_out.csv" if self.checkpoint == "final" else f"held_out_{self.checkpoint}.csv"

    def is_done(self, out: Path, trial: Trial) -> bool:
        return (trial_dir(out, trial) / self.file).exists()

    def __call__(self, out: Path, trial: Trial, base: dict[str, Any]) -> dict[str, Any]:
        return {"held_out_success": test_held_out(trial_dir(out, trial), trial, base, self)}


def test_held_out(run_dir: Path, trial: Trial, base: dict[str, Any], test: HeldOutTest) -> float:
    """Run the trial's final (or best) policy once on each held-out reach; writes the test's file, returns the
    success rate."""
    from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

    config = trial_config(trial, base)
    policy = load_run_policy(run_dir, test.checkpoint)
    rows = held_out_episodes(policy, config.env, held_out_subject(trial), trial.seed)
    atomic_write_csv(run_dir / test.file, rows, HELD_OUT_FIELDS)
    return float(np.mean([r["success"] for r in rows]))


def held_out_episodes(policy: Policy, options: EnvOptions, subjects: str, seed: int = 0) -> list[dict[str, Any]]:
    """One episode of `policy` on each reach of `subjects` (comma-separated) in the world of `options`, at the
    reach's grasp-point seed (the seeds of `solvable`: the same episodes for every policy); rows of
    HELD_OUT_FIELDS, `seed` recorded as the trial's."""
    seeds = reach_seeds(options)
    options = options.replace(subjects=subjects)
    rows = []
    for reach in options.human_reaches():
        env = reach_env(options, reach.name)
        episode = scored_episode(env, policy, seeds[reach.name])
        env.close()
        rows.append({"reach": reach.name, "subject": reach.subject, "seed": seed, "success": int(episode.success),
                     "outcome": episode.outcome, "return": round(episode.episode_return, 3)})  # fmt: skip
    return rows


def _count(rate: dict[str, Any]) -> tuple[int, int]:
    """(successes, episodes) of a `_rate`."""
    return int(round(rate["rate"] * rate["n"])), rate["n"]


def _rate(successes: Sequence[float]) -> dict[str, Any]:
    k, n = int(round(sum(successes))), len(successes)
    return {"rate": k / n if n else None, "ci95": list(wilson_interval(k, n)), "n": n}


def loso_summary(out: Path, trials: Sequence[Trial], base: dict[str, Any], test: HeldOutTest) -> dict[str, Any]:
    """Per held-out subject: the learned policy (all seeds' tests pooled), the fixed expert and the oracle, over all
    reaches and over solvable ones, and how the learned policy failed; then the mean over subjects."""
    experts = {held_out_subject(t): trial_config(t, base).expert for t in trials}
    members = {subject: expert_member(name) for subject, name in experts.items()}
    by_fold = any(k == "expert" for t in trials for k, _ in t.overrides)  # (expert=fold-rule)
    expert = FOLD_RULE if by_fold else experts[held_out_subject(trials[0])]
    oracle: dict[str, dict[str, Any]] = {}
    for path in sorted(oracle_dir(out).glob("*.csv")):
        oracle |= {r["reach"]: r for r in read_table(path)}
    tests: dict[str, list[dict[str, Any]]] = {}
    for t in trials:
        path = trial_dir(out, t) / test.file
        if path.exists():
            with open(path, newline="") as f:
                tests.setdefault(held_out_subject(t), []).extend(csv.DictReader(f))
    subjects: dict[str, Any] = {}
    for subject in sorted({held_out_subject(t) for t in trials}):
        rows = tests.get(subject, [])
        reaches = [r for r in oracle.values() if r["subject"] == subject]
        solvable = {r["reach"] for r in reaches if r["solvable"]}
        learned = [float(r["success"]) for r in rows]
        entry: dict[str, Any] = {
            "seeds": sorted({int(r["seed"]) for r in rows}),
            "learned": _rate(learned),
            "learned_solvable": _rate([float(r["success"]) for r in rows if r["reach"] in solvable]),
            "learned_by_seed": {s: float(np.mean([float(r["success"]) for r in rows if int(r["seed"]) == s]))
                                for s in sorted({int(r["seed"]) for r in rows})},
            "failures": {o: (sum(r["outcome"] == o for r in rows) / len(rows)) if rows else None for o in FAILURES},
        }  # fmt: skip
        member = members[subject]
        others = [r for r in oracle.values() if r["subject"] != subject]
        best = best_member(others) if others else None
        if best is not None:  # the member a fold would pick on its own training subjects: is it the expert used?
            entry["best_member_on_training_subjects"] = {"index": best, "is_the_expert": best == member}
        if reaches and best is not None:  # that member, a fixed rule chosen without the held-out subject
            entry["fold_rule"] = _rate([float(r["successes"][best] == "1") for r in reaches])
        if reaches:
            entry["expert"] = _rate([float(r["successes"][member] == "1") for r in reaches])
            entry["expert_solvable"] = _rate([float(r["successes"][member] == "1") for r in reaches if r["solvable"]])
            entry["paper_expert"] = _rate([float(r["expert_success"]) for r in reaches])
            entry["oracle"] = _rate([float(r["solvable"]) for r in reaches])
        subjects[subject] = entry
    tested = [e for e in subjects.values() if e["learned"]["n"] and "oracle" in e]  # folds with every column
    for e in tested:  # below the better fixed rule by more than the learned rate's own 95 % interval?
        rule = max((e["expert"], e.get("fold_rule", e["expert"])), key=lambda r: r["rate"])
        e["below_the_rule"] = bool(e["learned"]["ci95"][1] < rule["rate"])
        # ... or by more than the 95 % interval of the difference, which counts the rule's own sampling too
        low, high = difference_interval(*_count(e["learned"]), *_count(rule))
        e["learned_minus_rule"] = {"difference": e["learned"]["rate"] - rule["rate"], "ci95": [low, high]}
    mean = {c: float(np.mean(v)) for c in COLUMNS if (v := [e[c]["rate"] for e in tested if e[c]["rate"] is not None])}
    one = {"expert_member": FAMILY[members[next(iter(members))]]} if expert != FOLD_RULE else {
        "expert_members": {subject: FAMILY[m] | {"index": m} for subject, m in members.items()}}
    return {"expert": expert, **one, "checkpoint": test.checkpoint,
            "subjects": subjects, "mean_over_subjects": mean, "folds_in_mean": len(tested),
            "complete": len(tested) == len(subjects),
            "folds_below_the_rule": [s for s, e in subjects.items() if e.get("below_the_rule")],
            "folds_below_the_rule_by_difference": [
                s for s, e in subjects.items() if "learned_minus_rule" in e and e["learned_minus_rule"]["ci95"][1] < 0]}


def _cell(rate: dict[str, Any] | None) -> str:
    if not rate or rate["rate"] is None:
        return "-"
    lo, hi = rate["ci95"]
    return f"{100 * rate['rate']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def markdown_table(summary: dict[str, Any]) -> str:
    """One row per held-out subject and a mean row: success with 95 % Wilson intervals, failures of the learned."""
    lines = [
        f"| held-out subject | seeds | learned, all reaches | learned, solvable | fixed expert ({summary['expert']}) "
        "| expert, solvable | fixed rule chosen on the fold's training subjects | paper's expert | oracle (solvable) "
        "| learned: knocked over / never lifted / dropped |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for subject, e in summary["subjects"].items():
        failures = " / ".join("-" if v is None else f"{100 * v:.0f} %" for v in e["failures"].values())
        cells = [_cell(e.get(c)) for c in COLUMNS]
        lines.append(f"| {subject} | {len(e['seeds'])} | " + " | ".join(cells) + f" | {failures} |")
    m = summary["mean_over_subjects"]
    cells = [f"{100 * m[c]:.1f} %" if c in m else "-" for c in COLUMNS]
    lines.append(f"| **mean over the {summary['folds_in_mean']} tested folds** | | " + " | ".join(cells) + " | |")
    below = summary.get("folds_below_the_rule", [])
    lines.append(f"\nFolds where the learned policy's 95 % interval lies wholly below the better of the two fixed "
                 f"rules: {', '.join(below) if below else 'none'} (of {summary['folds_in_mean']} tested).")  # fmt: skip
    if "folds_below_the_rule_by_difference" in summary:
        gaps = [f"{s} {100 * g['difference']:+.1f} [{100 * g['ci95'][0]:+.1f}, {100 * g['ci95'][1]:+.1f}]"
                for s, e in summary["subjects"].items() if (g := e.get("learned_minus_rule"))]  # fmt: skip
        below = summary["folds_below_the_rule_by_difference"]
        lines.append(f"\nLearned minus the better rule, points, with the difference's 95 % interval (Newcombe): "
                     f"{'; '.join(gaps)}. Folds where that interval lies wholly below zero: "
                     f"{', '.join(below) if below else 'none'}.")  # fmt: skip
    picks = [e["best_member_on_training_subjects"]["is_the_expert"] for e in summary["subjects"].values()
             if "best_member_on_training_subjects" in e]  # fmt: skip
    if picks:
        lines.append(f"\nThe fixed expert is the member of the family best on the fold's own training subjects in "
                     f"{sum(picks)} of {len(picks)} folds.")  # fmt: skip
    return "\n".join(lines) + "\n"


def figure_png(summary: dict[str, Any], path: Path) -> None:
    """Per held-out subject: oracle, fixed expert, learned (all and solvable reaches), with 95 % intervals."""
    import matplotlib.pyplot as plt

    from prosthetic_grasp.experiments.plots import save_figure

    subjects = list(summary["subjects"])
    bars = (("oracle", "oracle (best of 48 expert variants)", "0.8"),
            ("expert", f"fixed expert ({summary['expert']})", "tab:orange"),
            ("learned", "learned, all reaches", "tab:blue"),
            ("learned_solvable", "learned, solvable reaches", "tab:cyan"))  # fmt: skip
    fig, ax = plt.subplots(figsize=(max(7.2, 0.9 * len(subjects) + 2), 4.2))
    width = 0.8 / len(bars)
    for j, (key, label, color) in enumerate(bars):
        x, y, err = [], [], []
        for i, subject in enumerate(subjects):
            rate = summary["subjects"][subject].get(key)
            if rate and rate["rate"] is not None:
                x.append(i + (j - (len(bars) - 1) / 2) * width)
                y.append(100 * rate["rate"])
                low, high = rate["ci95"]  # a Wilson bound can miss a rate of 0 or 1 by a rounding error
                err.append([100 * max(0.0, rate["rate"] - low), 100 * max(0.0, high - rate["rate"])])
        if x:
            ax.bar(x, y, width, yerr=np.array(err).T, color=color, label=label, capsize=2, ecolor="0.3")
    ax.set_xticks(range(len(subjects)), subjects)
    ax.set_xlabel("held-out subject")
    ax.set_ylabel("success on the held-out subject's reaches (%)")
    ax.set_ylim(0, 105)
    ax.axhline(85, color="grey", ls=":", lw=1, label="85 %")
    policy = "best checkpoint" if summary.get("checkpoint") == "best" else "final policy"
    ax.set_title(f"Leave one subject out: trained on the others, {policy} tested once per reach (95 % Wilson)",
                 fontsize=9)  # fmt: skip
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=len(bars) + 1)
    save_figure(fig, path)


def write_report(out: Path, summary: dict[str, Any]) -> list[Path]:
    """loso.json, loso.md and loso.png of a `loso_summary` (loso_best.* for the best checkpoints)."""
    stem = "loso" if summary.get("checkpoint", "final") == "final" else f"loso_{summary['checkpoint']}"
    files = [out / f"{stem}.json", out / f"{stem}.md", out / f"{stem}.png"]
    atomic_write_text(files[0], json.dumps(summary, indent=1))
    atomic_write_text(files[1], markdown_table(summary))
    figure_png(summary, files[2])
    return files


class LeaveOneSubjectOut:
    """The study as the `experiment` command runs it (study.Study): a fold per subject and seed, the oracle tables
    first, the held-out test after each fold's training, and its report (loso.json, loso.md, loso.png)."""

    name = NAME

    def plan(self, seeds: int, base: dict[str, Any], checkpoint: str) -> Plan:
        spec_base = {**DEFAULT_BASE, **base}
        by_fold = spec_base.get("expert") == FOLD_RULE
        options = study_options({**spec_base, "expert": "reach"} if by_fold else spec_base)
        subjects = study_subjects(options)
        # With expert=fold-rule every fold's config is checked with the `reach` expert until settle() reads the
        # fold's own rule from the oracle tables that prepare() makes.
        trials = make_trials(subjects, seeds, dict.fromkeys(subjects, "reach") if by_fold else None)
        each = {k: v for k, v in spec_base.items() if k != "subjects" and not (by_fold and k == "expert")}
        return Plan(trials, each, spec_base, HeldOutTest(checkpoint), context=options)

    def settle(self, out: Path, plan: Plan) -> Plan:
        if plan.spec_base.get("expert") != FOLD_RULE:
            return plan
        subjects = sorted({held_out_subject(t) for t in plan.trials})
        seeds = len({t.seed for t in plan.trials})
        trials = make_trials(subjects, seeds, fold_rules(out, subjects))
        return Plan(trials, plan.base, plan.spec_base, plan.after, plan.context)

    def prepare(self, out: Path, plan: Plan, sources: Sequence[Path], workers: int, progress: bool) -> StudyReport:
        """The oracle tables: taken from `sources` of the same world where they have them, the rest computed."""
        from tqdm import tqdm

        taken = take_oracle_tables(out, plan.context, sources)
        remaining = oracle_reaches(out, plan.context)
        bar = tqdm(total=remaining, unit="reach", desc="oracle (48 expert variants)",
                   disable=not (progress and remaining))  # fmt: skip
        try:
            build_oracle(out, plan.context, workers, on_done=lambda i, row: bar.update(1))
        finally:
            bar.close()
        return StudyReport(taken_from=taken)

    def report(self, out: Path, plan: Plan) -> StudyReport:
        assert isinstance(plan.after, HeldOutTest)
        summary = loso_summary(out, plan.trials, plan.base, plan.after)
        mean = summary["mean_over_subjects"]
        line = "held-out subjects, mean success: " + ", ".join(f"{k.replace('_', ' ')} {100 * v:.1f} %"
                                                               for k, v in mean.items())  # fmt: skip
        return StudyReport(summary=summary, files=write_report(out, summary), headline=line if mean else "")
