"""Leave one subject out on recorded reaches: folds, the reach-by-reach test, the report, resuming, bad input."""

import csv
import json
import shutil
from pathlib import Path

import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.rollout import run_episode
from prosthetic_grasp.experiments.studies.human_loso import DEFAULT_BASE, held_out_subject, make_trials
from prosthetic_grasp.experiments.studies.loso_oracle import (
    expert_member,
    reach_seeds,
    study_options,
    take_oracle_tables,
)
from prosthetic_grasp.experiments.studies.solvability import reach_env, reach_outcomes
from prosthetic_grasp.experiments.training.config import make_config
from prosthetic_grasp.expert import ScriptedExpert

ORIGINALS = Path(__file__).resolve().parent / "data" / "human_reaches"  # original recordings (README there)
TINY = ["--frames", "300", "--set", "learning_starts=100", "--set", "epoch_frames=150", "--set", "test_episodes=1",
        "--set", "test_every_epochs=1", "--set", "checkpoint_every_epochs=1", "--set", "hidden=32",
        "--set", "batch_size=32", "--set", "buffer_size=5000"]  # fmt: skip


@pytest.fixture
def lab(tmp_path):
    """Recordings of two subjects in the original format, as a lab would bring them."""
    d = tmp_path / "lab"
    (d / "meta").mkdir(parents=True)
    for name in ("01_fl_01", "02_nr_03"):
        shutil.copy(ORIGINALS / f"{name}.json", d)
        shutil.copy(ORIGINALS / "meta" / f"{name}_meta.json", d / "meta")
    return d


def test_each_fold_trains_on_every_other_subject():
    trials = make_trials(["01", "02", "03"], seeds=2)
    assert [t.name for t in trials[:3]] == ["holdout-01-seed0", "holdout-02-seed0", "holdout-03-seed0"]
    assert {t.seed for t in trials} == {0, 1}
    for t in trials:
        training = dict(t.overrides)["subjects"].split(",")
        assert held_out_subject(t) not in training and len(training) == 2


def test_human_preset_trains_on_every_shipped_subject_with_the_reach_expert():
    config = make_config(preset="human")
    assert config.env.transport == "human" and config.env.subjects == "" and config.expert == "reach"
    assert config.residual  # residual learning on that expert (docs/results.md, since 2026-12-18)
    assert len(config.env.human_reaches()) == 512
    assert make_config(preset="human", subjects="01,02").env.subjects == "01,02"
    assert make_config(preset="human", transport="min_jerk").env.transport == "min_jerk"


def test_a_held_out_reach_is_tested_at_the_grasp_point_the_oracle_tried():
    options = EnvOptions(transport="human")
    seed = reach_seeds(options)["05_fr_07"]
    member = expert_member("reach")
    outcome = reach_outcomes(options, "05_fr_07", seed)
    episode = run_episode(reach_env(options.replace(obs_set="O3"), "05_fr_07"), ScriptedExpert.preset("reach"), seed)
    assert episode.success == (outcome["successes"][member] == "1")


def test_loso_on_a_lab_directory_reports_per_subject_and_resumes(lab, tmp_path, capsys):
    out = tmp_path / "loso"
    study = ["experiment", "human-loso", "--reaches", str(lab), "--seeds", "1", "--workers", "1", *TINY]
    argv = [*study, "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "held-out subjects, mean success: learned" in printed
    for subject, trained_on in (("01", "02"), ("02", "01")):
        trial = out / "trials" / f"holdout-{subject}-seed0"
        assert json.loads((trial / "config.json").read_text())["env"]["subjects"] == trained_on
        rows = list(csv.DictReader((trial / "held_out.csv").open()))
        assert [r["subject"] for r in rows] == [subject]
        assert rows[0]["outcome"] in ("success", "knocked over", "never lifted", "lifted, then dropped")
        assert (out / "oracle" / f"{subject}.csv").exists()
    summary = json.loads((out / "loso.json").read_text())
    assert summary["complete"] and set(summary["subjects"]) == {"01", "02"}
    oracle = {r["reach"]: r for s in ("01", "02") for r in csv.DictReader((out / "oracle" / f"{s}.csv").open())}
    for subject, entry in summary["subjects"].items():
        assert entry["learned"]["n"] == 1 and entry["oracle"]["n"] == 1 and 0 <= entry["expert"]["rate"] <= 1
        # the fixed rule a fold chooses on its training subject, measured on its held-out one
        other = next(r for r in oracle.values() if r["subject"] != subject)
        mine = next(r for r in oracle.values() if r["subject"] == subject)
        chosen = entry["best_member_on_training_subjects"]["index"]
        assert other["successes"][chosen] == max(other["successes"])
        assert entry["fold_rule"]["rate"] == float(mine["successes"][chosen] == "1")
        rule = max(entry["expert"]["rate"], entry["fold_rule"]["rate"])
        assert (subject in summary["folds_below_the_rule"]) == (entry["learned"]["ci95"][1] < rule)
        gap = entry["learned_minus_rule"]  # the difference's own interval holds it
        assert gap["difference"] == entry["learned"]["rate"] - rule
        assert gap["ci95"][0] <= gap["difference"] <= gap["ci95"][1]
        assert (subject in summary["folds_below_the_rule_by_difference"]) == (gap["ci95"][1] < 0)
    table = (out / "loso.md").read_text()
    assert "\n| 01 | 1 |" in table and "\n| 02 | 1 |" in table and "mean over the 2 tested folds" in table
    assert "of 2 folds" in table and "Newcombe" in table
    assert "fixed rule chosen on the fold's training subjects" in table
    assert (out / "loso.png").stat().st_size > 0
    before = {p: p.stat().st_mtime_ns for p in out.rglob("held_out.csv")}
    assert main(argv) == 0  # everything is done: nothing is trained or tested again
    assert {p: p.stat().st_mtime_ns for p in out.rglob("held_out.csv")} == before
    # The same trials' best checkpoints, tested in files of their own; nothing is trained again.
    policies = {p: p.stat().st_mtime_ns for p in out.rglob("policy.pt")}
    assert main([*argv, "--checkpoint", "best"]) == 0
    assert {p: p.stat().st_mtime_ns for p in out.rglob("policy.pt")} == policies
    assert {p: p.stat().st_mtime_ns for p in out.rglob("held_out.csv")} == before
    assert len(list(out.rglob("held_out_best.csv"))) == 2
    best = json.loads((out / "loso_best.json").read_text())
    assert best["checkpoint"] == "best" and best["complete"] and summary["checkpoint"] == "final"
    assert (out / "loso_best.md").exists() and (out / "loso_best.png").stat().st_size > 0
    # A second study of the same world takes the trials and the oracle tables instead of redoing them.
    again = tmp_path / "again"
    assert main([*study, "--out", str(again), "--reuse", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "took the oracle tables of subject(s) 01, 02 from" in printed and "reused 2 finished trial(s)" in printed
    for subject in ("01", "02"):
        assert (again / "oracle" / f"{subject}.csv").read_text() == (out / "oracle" / f"{subject}.csv").read_text()
    # A study rebuilt from its small files (scripts/sync_study_docs.sh keeps no policies) is finished as it was.
    report = (out / "loso.json").read_text()
    for trial in (out / "trials").iterdir():
        for kept in trial.iterdir():
            if kept.name not in ("config.json", "metrics.csv", "held_out.csv"):
                shutil.rmtree(kept) if kept.is_dir() else kept.unlink()
    assert main(argv) == 0
    assert not list(out.rglob("policy.pt")) and (out / "loso.json").read_text() == report
    # ... but a checkpoint it never tested cannot be: it refuses instead of training the folds over their metrics.
    metrics = {p: p.read_bytes() for p in out.rglob("metrics.csv")}
    capsys.readouterr()
    assert main([*argv, "--checkpoint", "best"]) == 2
    assert "holdout-01-seed0 was trained to its budget but its policy.pt is gone" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in out.rglob("metrics.csv")} == metrics


def test_each_fold_can_learn_on_the_fixed_rule_it_chooses_on_its_training_subjects(lab, tmp_path):
    out = tmp_path / "fold-rule"
    argv = ["experiment", "human-loso", "--reaches", str(lab), "--seeds", "1", "--workers", "1", *TINY,
            "--set", "expert=fold-rule", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads((out / "loso.json").read_text())
    assert summary["expert"] == "fold-rule" and summary["complete"]
    for subject, entry in summary["subjects"].items():
        config = json.loads((out / "trials" / f"holdout-{subject}-seed0" / "config.json").read_text())
        best = entry["best_member_on_training_subjects"]
        assert config["expert"] == f"member:{best['index']}" and best["is_the_expert"]
        assert summary["expert_members"][subject]["index"] == best["index"] and entry["expert"] == entry["fold_rule"]
    assert json.loads((out / "sweep.json").read_text())["base"]["expert"] == "fold-rule"
    assert main([*argv, "--report-only"]) == 0 and json.loads((out / "loso.json").read_text()) == summary


def test_oracle_tables_are_taken_only_from_a_study_of_the_same_world(lab, tmp_path):
    def study(name: str, **base: object) -> tuple[Path, EnvOptions]:
        d = tmp_path / name
        (d / "oracle").mkdir(parents=True)
        base = {**DEFAULT_BASE, "reaches": str(lab), **base}
        (d / "sweep.json").write_text(json.dumps({"experiment": "human-loso", "seeds": 1, "base": base}))
        return d, study_options(base)

    rigid, options = study("rigid")
    (rigid / "oracle" / "01.csv").write_text("reach,subject\n01_fl_01,01\n")
    compliant, _ = study("compliant", carry="compliant")
    (compliant / "oracle" / "02.csv").write_text("reach,subject\n02_nr_03,02\n")
    history, with_history = study("history", obs_history=2)  # the policy's view: the same tables
    assert take_oracle_tables(history, with_history, [compliant, rigid]) == {"01": rigid}
    assert (history / "oracle" / "01.csv").read_text() == (rigid / "oracle" / "01.csv").read_text()
    assert not (history / "oracle" / "02.csv").exists()  # another carry: another world, built anew
    assert take_oracle_tables(tmp_path / "fresh", options, [tmp_path / "not-a-study"]) == {}


def test_loso_refuses_bad_requests_in_one_line(lab, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    for argv, needle in ((["--subjects", "01"], "at least 2 subjects"),
                         (["--reaches", str(lab), "--subjects", "01"], "at least 2 subjects"),
                         (["--reaches", str(empty)], str(empty)),
                         (["--subjects", "01,09"], "unknown subject 09"),
                         (["--set", "transport=min_jerk"], "drop transport=min_jerk"),
                         (["--checkpoint", "newest"], "unknown checkpoint 'newest'")):  # fmt: skip
        assert main(["experiment", "human-loso", "--out", str(tmp_path / "x"), *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert needle in err and len(err.splitlines()) == 1, err
    assert main(["experiment", "fig4a", "--reaches", str(lab), "--out", str(tmp_path / "y")]) == 2
    assert "--reaches is for human-loso" in capsys.readouterr().err
    assert main(["experiment", "fig4a", "--checkpoint", "best", "--out", str(tmp_path / "y")]) == 2
    assert "it is for human-loso" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


@pytest.mark.slow
def test_loso_runs_its_folds_on_ray_too(lab, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "loso-ray"
    argv = ["experiment", "human-loso", "--engine", "ray", "--workers", "2", "--reaches", str(lab), "--seeds", "1",
            "--out", str(out), *TINY]  # fmt: skip
    assert main(argv) == 0
    assert sorted(p.parent.name for p in out.rglob("held_out.csv")) == ["holdout-01-seed0", "holdout-02-seed0"]
    assert json.loads((out / "loso.json").read_text())["complete"]


def test_figure_draws_rates_whose_wilson_bound_rounds_below_them(tmp_path):
    from prosthetic_grasp.experiments.studies.human_loso import figure_png

    perfect = {"rate": 1.0, "ci95": [0.94, 0.9999999999999999], "n": 63}  # as the Wilson interval of 63/63 comes out
    summary = {"expert": "reach", "subjects": {"08": {k: perfect for k in ("oracle", "expert", "learned",
                                                                             "learned_solvable")}}}  # fmt: skip
    figure_png(summary, tmp_path / "loso.png")
    assert (tmp_path / "loso.png").stat().st_size > 0
