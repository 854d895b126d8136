"""scripts/object_students.py: which trials teach, what it refuses, and its table from the parts' files."""

import importlib.util
import json
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "object_students.py"
spec = importlib.util.spec_from_file_location("object_students", SCRIPT)
object_students = importlib.util.module_from_spec(spec)
spec.loader.exec_module(object_students)


def test_every_trained_seed_of_the_study_teaches(tmp_path):
    for trial, trained in (("daily-seed0", True), ("daily-seed2", True), ("daily-seed1", False)):
        (tmp_path / "trials" / trial).mkdir(parents=True)
        if trained:
            (tmp_path / "trials" / trial / "config.json").write_text("{}")
    assert {s: t.name for s, t in object_students.teachers(tmp_path).items()} == {0: "daily-seed0", 2: "daily-seed2"}


def test_a_folder_that_is_not_a_daily_objects_study_is_refused_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["object_students.py", str(tmp_path), "--out", str(tmp_path / "students")])
    assert object_students.main() == 2
    assert "give a daily-objects folder" in capsys.readouterr().err and not (tmp_path / "students").exists()


def test_the_table_pools_the_seeds_of_each_part_and_takes_the_scripted_policies_once(tmp_path):
    def row(policy, rate):
        return {"label": "plum", "policy": policy, "success_rate": rate, "episodes": 10}

    for seed, student in ((0, 0.9), (1, 0.7)):
        for part, rows in (("teacher-lift", [row("trained", 1.0), row("object expert", 0.8)]),
                           ("student-lift", [row("trained", student)])):  # fmt: skip
            (tmp_path / f"seed-{seed}" / part).mkdir(parents=True)
            (tmp_path / f"seed-{seed}" / part / "objects.json").write_text(json.dumps(rows))
    result = object_students.summary(tmp_path, [0, 1])
    assert result["student-lift"]["plum"]["pooled"]["rate"] == 0.8 and result["student-lift"]["plum"]["median"] == 0.8
    assert result["object expert-lift"]["plum"]["pooled"]["n"] == 10  # the same episodes in each seed: once
    table = object_students.markdown(result, ["plum"])
    assert table.splitlines()[0] == "| item | object expert, lift | teacher, lift | student, lift |"
    assert "| plum | 80 % [" in table
