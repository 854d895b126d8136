"""The daily-object generalist as an experiment: seeds of the daily preset, each measured per item, on the cylinder
and over the grid after training, the report, resuming from the measurements, bad input."""

import json
import shutil
from pathlib import Path

import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.experiments.studies import experiment
from prosthetic_grasp.experiments.studies.daily_objects import NAME, DailyObjects, ObjectEvaluation

TINY = ["--frames", "300", "--set", "learning_starts=100", "--set", "epoch_frames=150", "--set", "test_episodes=1",
        "--set", "test_every_epochs=1", "--set", "checkpoint_every_epochs=1", "--set", "hidden=32",
        "--set", "batch_size=32", "--set", "buffer_size=5000", "--set", "objects=paper_cylinder,plum"]  # fmt: skip


@pytest.fixture
def small(monkeypatch):
    """The study with measurements small enough for a test: 2 episodes per item, 3 on the cylinder, one family."""
    measured = ObjectEvaluation(object_episodes=2, cylinder_episodes=3, grid_episodes=1, families="object_mass")
    monkeypatch.setitem(experiment.STUDIES, NAME, DailyObjects(measured))


def test_each_seed_is_measured_after_training_and_reported_per_item(small, tmp_path, capsys):
    out = tmp_path / "daily"
    assert main(["experiment", NAME, "--seeds", "2", "--workers", "2", *TINY, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "2 items over seed(s) 0, 1: mean of medians" in printed
    for seed in (0, 1):
        trial = out / "trials" / f"daily-seed{seed}"
        assert json.loads((trial / "config.json").read_text())["preset"].startswith("daily@")
        measured = trial / "evaluation-final"
        items = {r["label"] for r in json.loads((measured / "objects.json").read_text()) if r["policy"] == "trained"}
        assert items == {"paper_cylinder", "plum"}
        assert json.loads((measured / "cylinder.json").read_text())["episodes"] == 3
        grid = json.loads((measured / "robustness.json").read_text())
        assert {r["family"] for r in grid} == {"nominal", "object_mass"}
        assert {r["policy"] for r in grid} == {"trained", "expert"}
    summary = json.loads((out / "daily.json").read_text())
    assert summary["seeds_evaluated"] == [0, 1] and set(summary["items"]) == {"paper_cylinder", "plum"}
    for entry in summary["items"].values():  # the pooled interval holds both seeds' episodes
        assert entry["learned_pooled"]["n"] == 4 and len(entry["learned_by_seed"]) == 2
        assert set(entry["scripted"]) >= {"expert", "object expert"}
    manifest = json.loads((out / "manifest.json").read_text())  # what wrote the folder, with its request
    assert manifest["settings"]["experiment"] == NAME and manifest["settings"]["base"]["preset"] == "daily"
    table = (out / "daily.md").read_text()
    assert "| plum |" in table and "Cells of levels 1-2 below 90 %" in table


def test_a_study_rebuilt_from_its_measurements_reports_without_training(small, tmp_path):
    out = tmp_path / "daily"
    assert main(["experiment", NAME, "--seeds", "1", *TINY, "--out", str(out)]) == 0
    trial = out / "trials" / "daily-seed0"
    (trial / "policy.pt").unlink()  # docs/data keeps a trial's config, metrics and measurements, not its policy
    (out / "daily.json").unlink()
    assert main(["experiment", NAME, "--seeds", "1", *TINY, "--out", str(out)]) == 0  # finished: nothing retrains
    assert not (trial / "policy.pt").exists()
    assert json.loads((out / "daily.json").read_text())["seeds_evaluated"] == [0]


def test_best_checkpoint_has_its_own_files_and_bad_checkpoint_is_refused(small, tmp_path, capsys):
    out = tmp_path / "daily"
    assert main(["experiment", NAME, "--seeds", "1", *TINY, "--checkpoint", "best", "--out", str(out)]) == 0
    assert (out / "trials" / "daily-seed0" / "evaluation-best" / "objects.json").exists()
    assert (out / "daily_best.md").exists() and not (out / "daily.md").exists()
    capsys.readouterr()
    assert main(["experiment", NAME, "--seeds", "1", "--checkpoint", "latest", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown checkpoint 'latest'" in err[0] and "final or best" in err[0]
    assert not (tmp_path / "x").exists()


DOCS_DATA = Path(__file__).resolve().parent.parent / "docs" / "data"


@pytest.mark.parametrize("folder", sorted(p.parent.name for p in DOCS_DATA.glob("daily-*/sweep.json")))
def test_each_daily_folder_of_the_docs_is_this_experiments_report(folder, tmp_path):
    """docs/data/daily-* hold what `experiment daily-objects` writes: its report, rebuilt from the trials' files
    by --report-only, is the committed one."""
    out = tmp_path / folder
    shutil.copytree(DOCS_DATA / folder, out)
    (out / "daily_best.md").unlink()
    spec = json.loads((out / "sweep.json").read_text())
    assert spec["experiment"] == NAME
    experiment.run_experiment(NAME, spec["seeds"], base=spec["base"], out=out, report_only=True, progress=False,
                              checkpoint="best")  # fmt: skip
    assert (out / "daily_best.md").read_text() == (DOCS_DATA / folder / "daily_best.md").read_text()
