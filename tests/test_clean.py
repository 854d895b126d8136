"""`prosthetic-grasp clean`: finished runs and a sweep's finished trials shrink; nothing else is touched."""

import json
import shutil

from test_training import TINY_FLAGS

from prosthetic_grasp.cli import main
from prosthetic_grasp.experiments.training.cleaning import disk_usage
from prosthetic_grasp.experiments.training.run_dir import lock_run_dir


def _finished_run(path):
    assert main(["train", "--no-progress", "--seed", "0", *TINY_FLAGS, "--out", str(path)]) == 0
    return path


def _files(path):
    return sorted(str(p.relative_to(path)) for p in path.rglob("*") if p.is_file())


def test_clean_a_run_keeps_its_policies_and_prints_what_it_freed(tmp_path, capsys):
    run = _finished_run(tmp_path / "run")
    stale = run / "checkpoints" / ".ckpt_0000000400.tmp.pt"  # what a killed write leaves
    stale.write_bytes(b"x" * 1000)
    capsys.readouterr()
    assert main(["clean", str(run), "--json"]) == 0  # resumable: the last checkpoint and its segments stay
    report = json.loads(capsys.readouterr().out)
    assert report["freed_bytes"] == 1000 and not stale.exists()
    assert any(p.startswith("checkpoints/ckpt_0000000600") for p in _files(run))
    before = disk_usage(run)
    assert main(["clean", str(run), "--keep", "policies"]) == 0
    out = capsys.readouterr().out
    assert "freed" in out and not (run / "checkpoints").exists() and disk_usage(run) < before / 2
    for kept in ("policy.pt", "best_policy.pt", "config.json", "metrics.csv", "learning_curve.png"):
        assert (run / kept).is_file()
    assert main(["evaluate", str(run), "--episodes", "1", "--json"]) == 0


def test_clean_a_sweep_shrinks_finished_trials_and_leaves_the_others(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    (sweep / "trials").mkdir(parents=True)
    (sweep / "sweep.json").write_text("{}")
    finished = _finished_run(sweep / "trials" / "RL-seed0")
    unfinished = sweep / "trials" / "RL-seed1"
    shutil.copytree(finished, unfinished)
    (unfinished / "policy.pt").unlink()
    training = sweep / "trials" / "RL-seed2"
    shutil.copytree(finished, training)
    held = lock_run_dir(training, "pid 1")  # as a trainer holds it
    try:
        untouched = {d: _files(d) for d in (unfinished, training)}
        capsys.readouterr()
        assert main(["clean", str(sweep), "--keep", "policies"]) == 0
    finally:
        held.close()
    out = capsys.readouterr().out
    assert "RL-seed1 is not finished" in out and "RL-seed2 is being trained by pid 1" in out
    assert "in 1 run(s)" in out and not (finished / "checkpoints").exists()
    assert {d: _files(d) for d in (unfinished, training)} == untouched


def test_clean_refuses_what_it_must_not_touch_in_one_line(tmp_path, capsys):
    run = _finished_run(tmp_path / "run")
    files = _files(run)
    (tmp_path / "other").mkdir()
    held = lock_run_dir(run, "pid 7")
    try:
        for argv, needle in ((["clean", str(tmp_path / "other")], "neither a run directory"),
                             (["clean", str(run)], "being trained by pid 7"),
                             (["clean", str(run), "--keep", "nothing"], "invalid choice: 'nothing'")):  # fmt: skip
            capsys.readouterr()
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's own errors
                code = exc.code
            err = capsys.readouterr().err.strip()
            assert code == 2 and needle in err and len(err.splitlines()) == 1, err
    finally:
        held.close()
    assert _files(run) == files
