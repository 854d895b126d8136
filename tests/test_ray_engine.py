"""Figure sweeps on the Ray engine (Ray started on this machine): table, figure, resume, failures, bad input."""

import csv

import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.experiments.sweeps import make_trials, trial_dir

pytest.importorskip("ray")

TINY_SET = ["--set=learning_starts=100", "--set=epoch_frames=100", "--set=test_every_epochs=1",
            "--set=test_episodes=1", "--set=hidden=32", "--set=buffer_size=5000", "--set=batch_size=32"]  # fmt: skip


def test_ray_sweep_writes_the_table_resumes_and_names_a_failed_trial(tmp_path, capsys):
    out = tmp_path / "fig4a"
    args = ["experiment", "fig4a", "--engine", "ray", "--workers", "2", "--frames", "200", "--out", str(out), *TINY_SET]
    assert main([*args, "--seeds", "1"]) == 0
    first = {t.name: (trial_dir(out, t) / "policy.pt").stat().st_mtime_ns for t in make_trials("fig4a", 1)}
    # Seed 1 of RL cannot write its run directory: that trial fails, the others finish.
    (out / "trials" / "RL-seed1").write_text("not a directory")
    assert main([*args, "--seeds", "2"]) == 1
    assert "trial RL-seed1 failed" in capsys.readouterr().err
    for trial in make_trials("fig4a", 1):  # finished trials were only read
        assert (trial_dir(out, trial) / "policy.pt").stat().st_mtime_ns == first[trial.name]
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert {(r["setting"], r["seed"]) for r in rows} == {("RL", "0"), ("RL+IL", "0"), ("RL+IL", "1")}
    assert (out / "fig4a.png").exists()
    assert list((out / "ray_results").iterdir())  # Tune's files live in the experiment directory


def test_ray_bad_input_is_refused_before_any_trial(tmp_path, capsys):
    out = tmp_path / "x"
    assert main(["experiment", "fig4a", "--engine", "ray", "--address", "127.0.0.1:9", "--out", str(out)]) == 2
    assert "does not answer" in capsys.readouterr().err
    assert main(["experiment", "fig4a", "--engine", "ray", "--address", "nonsense", "--out", str(out)]) == 2
    assert main(["experiment", "fig4a", "--address", "127.0.0.1:6379", "--out", str(out)]) == 2
    assert "--address needs --engine ray" in capsys.readouterr().err
    assert not out.exists()
