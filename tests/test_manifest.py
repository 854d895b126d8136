"""manifest.json: a run directory and an experiment folder say which command, commit, version and machine wrote them."""

import json

from prosthetic_grasp import __version__
from prosthetic_grasp.cli import main
from prosthetic_grasp.experiments.training.manifest import command_line

TINY = ["--frames=300", "--learning-starts=100", "--epoch-frames=150", "--test-every-epochs=1",
        "--test-episodes=1", "--checkpoint-every-epochs=1", "--buffer-size=5000", "--hidden=32", "--batch-size=32",
        "--no-progress"]  # fmt: skip


def test_a_run_records_each_start_and_resume(tmp_path, monkeypatch):
    run = tmp_path / "run"
    monkeypatch.setattr("sys.argv", ["/usr/bin/prosthetic-grasp", "train", "--out", str(run)])
    assert main(["train", *TINY, "--out", str(run)]) == 0
    first = json.loads((run / "manifest.json").read_text())
    assert first["command"] == f"prosthetic-grasp train --out {run}"
    assert first["package_version"] == __version__ and first["settings"]["frames"] == 300
    assert first["machine"]["cores"] >= 1 and first["date"].endswith("+00:00") and first["history"] == []
    assert first["source"] is None or len(first["source"]["commit"]) == 40  # a checkout: its commit
    assert main(["train", "--resume", str(run), "--frames=450", "--no-progress"]) == 0
    second = json.loads((run / "manifest.json").read_text())
    assert second["settings"]["frames"] == 450 and [h["date"] for h in second["history"]] == [first["date"]]


def test_the_command_line_is_the_one_a_person_types_again():
    assert command_line(["/venv/bin/prosthetic-grasp", "train", "--out", "my runs/a"]) == \
        "prosthetic-grasp train --out 'my runs/a'"  # fmt: skip
