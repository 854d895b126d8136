"""scripts/distill_study.py: which fold policies teach, and what it refuses."""

import importlib.util
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "distill_study.py"
spec = importlib.util.spec_from_file_location("distill_study", SCRIPT)
distill_study = importlib.util.module_from_spec(spec)
spec.loader.exec_module(distill_study)


def test_each_fold_is_taught_by_the_asked_seed_or_the_lowest_seed_that_kept_its_policy(tmp_path):
    for trial, kept in (("holdout-01-seed0", True), ("holdout-01-seed1", True), ("holdout-02-seed0", False),
                        ("holdout-02-seed2", True), ("holdout-02-seed1", True), ("holdout-03-seed1", False)):
        (tmp_path / "trials" / trial).mkdir(parents=True)
        if kept:
            (tmp_path / "trials" / trial / "policy.pt").write_bytes(b"")
    chosen = distill_study.teachers(tmp_path, seed=1)
    assert {s: t.name for s, t in chosen.items()} == {"01": "holdout-01-seed1", "02": "holdout-02-seed1"}
    assert distill_study.teachers(tmp_path, seed=0)["02"].name == "holdout-02-seed1"  # seed 0 lost its policy


def test_a_folder_that_is_not_a_study_is_refused_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["distill_study.py", str(tmp_path), "--out", str(tmp_path / "students")])
    assert distill_study.main() == 2
    assert "has no trials/" in capsys.readouterr().err and not (tmp_path / "students").exists()
