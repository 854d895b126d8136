"""Figure sweeps on the local engine: table, figure, resume, failures."""

import contextlib
import csv
import json
import sys
from pathlib import Path

import pytest
from conftest import reaped

from prosthetic_grasp.cli import main
from prosthetic_grasp.experiments.studies.process_pool import default_workers
from prosthetic_grasp.experiments.studies.sweeps import make_trials, trial_dir

TINY_SET = ["--set=learning_starts=100", "--set=epoch_frames=100", "--set=test_every_epochs=1",
            "--set=test_episodes=1", "--set=hidden=32", "--set=buffer_size=5000", "--set=batch_size=32"]  # fmt: skip

pytestmark = pytest.mark.xdist_group("processes")  # sweeps start worker processes: one at a time


def test_tiny_sweep_writes_the_table_and_the_figure_and_resumes_without_rerunning(tmp_path, capsys):
    out = tmp_path / "fig4a"
    args = ["experiment", "fig4a", "--workers", "2", "--frames", "300", "--out", str(out), *TINY_SET,
            "--set=checkpoint_every_epochs=1"]  # fmt: skip
    assert main([*args, "--seeds", "1"]) == 0
    first = {t.name: (trial_dir(out, t) / "policy.pt").stat().st_mtime_ns for t in make_trials("fig4a", 1)}
    assert main([*args, "--seeds", "2"]) == 0  # the seed-0 trials are finished and only read
    for trial in make_trials("fig4a", 1):
        assert (trial_dir(out, trial) / "policy.pt").stat().st_mtime_ns == first[trial.name]
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert set(rows[0]) == {"setting", "seed", "epoch", "agent_episodes", "frames", "test_return", "test_success"}
    assert {(r["setting"], r["seed"]) for r in rows} == {("RL", "0"), ("RL", "1"), ("RL+IL", "0"), ("RL+IL", "1")}
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"RL", "RL+IL"}
    assert {"mean", "mean_ci", "iqm", "iqm_ci"} <= set(summary["RL"]["final_return"])
    table = (out / "summary.md").read_text().splitlines()  # header, rule, one row per setting
    assert len(table) == 4 and table[2].startswith("| RL | 2 |") and table[3].startswith("| RL+IL | 2 |")
    assert (out / "fig4a.png").stat().st_size > 1000
    for trial in make_trials("fig4a", 2):  # a finished trial keeps its newest checkpoint only
        assert len(list((trial_dir(out, trial) / "checkpoints").glob("ckpt_*.pt"))) == 1


def test_finished_trials_are_reused_across_experiments_and_reported_without_training(tmp_path, capsys):
    fig4a, fig4b = tmp_path / "fig4a", tmp_path / "fig4b"
    common = ["--seeds", "1", "--workers", "1", "--frames", "200", *TINY_SET]
    assert main(["experiment", "fig4a", "--out", str(fig4a), *common]) == 0
    capsys.readouterr()
    # an unfinished trial (tests written, no policy.pt yet) must not count as a final score
    partial = fig4b / "trials" / "beta_0.5-seed0"
    partial.mkdir(parents=True)
    (partial / "metrics.csv").write_text((fig4a / "trials" / "RL-seed0" / "metrics.csv").read_text())

    assert main(["experiment", "fig4b", "--out", str(fig4b), "--reuse", str(fig4a), "--report-only", *common]) == 0
    printed = capsys.readouterr().out
    assert "reused 2 finished trial(s)" in printed and "2 of 7 trials finished" in printed
    for a_name, b_name in (("RL-seed0", "beta_0-seed0"), ("RL_IL-seed0", "beta_0.3-seed0")):
        a, b = fig4a / "trials" / a_name / "policy.pt", fig4b / "trials" / b_name / "policy.pt"
        assert b.read_bytes() == a.read_bytes()
    assert not (fig4b / "trials" / "beta_0.1-seed0").exists()  # report-only trains nothing
    rows = list(csv.DictReader((fig4b / "results.csv").open()))
    assert {r["setting"] for r in rows} == {"beta=0", "beta=0.3"}
    assert set(json.loads((fig4b / "summary.json").read_text())) == {"beta=0", "beta=0.3"}

    other = tmp_path / "fig4b-longer"  # another budget is another config: nothing to reuse
    longer = ["experiment", "fig4b", "--out", str(other), "--reuse", str(fig4a), "--report-only", *common]
    longer[longer.index("200")] = "300"
    assert main(longer) == 2  # no trials there yet
    (other / "trials").mkdir(parents=True)
    assert main(longer) == 0
    assert "reused" not in capsys.readouterr().out
    assert main(["experiment", "fig4b", "--out", str(other), "--reuse", str(tmp_path / "nowhere")]) == 2
    assert "--reuse" in capsys.readouterr().err


def test_failing_trial_gives_a_non_zero_exit_naming_it(tmp_path, capsys):
    out = tmp_path / "fig4a"
    (out / "trials").mkdir(parents=True)
    (out / "trials" / "RL-seed0").write_text("not a directory")  # this trial cannot write its run
    code = main(["experiment", "fig4a", "--seeds", "1", "--workers", "1", "--frames", "200", "--out", str(out),
                 *TINY_SET])  # fmt: skip
    assert code == 1
    err = capsys.readouterr().err
    assert "trial RL-seed0 failed" in err


def test_bad_sweep_input_is_refused_before_any_trial(tmp_path, capsys):
    out = tmp_path / "x"
    assert main(["experiment", "fig4a", "--workers", "999", "--out", str(out)]) == 2
    assert main(["experiment", "fig4a", "--engine", "spark", "--out", str(out)]) == 2
    assert main(["experiment", "fig4a", "--set", "lr=-1", "--out", str(out)]) == 2
    assert main(["experiment", "fig4a", "--set", "nonsense=1", "--out", str(out)]) == 2
    assert main(["experiment", "fig4b", "--set", "beta=0.5", "--out", str(out)]) == 2  # fig4b varies beta
    capsys.readouterr()
    all_cores = str(default_workers())
    assert main(["experiment", "fig4a", "--set", "collector=process", "--workers", all_cores, "--out", str(out)]) == 2
    assert "collector=process takes two cores a trial" in capsys.readouterr().err
    assert not out.exists()


def test_sweep_killed_with_sigkill_resumes_from_checkpoints_and_skips_finished(tmp_path):
    """SIGKILL the whole sweep (workers too) mid-run; the same command then resumes each unfinished trial."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "fig4a"
    cmd = [sys.executable, "-m", "prosthetic_grasp.cli", "experiment", "fig4a", "--seeds", "1", "--workers", "2",
           "--frames", "600", "--out", str(out), *TINY_SET, "--set=checkpoint_every_epochs=1"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    with reaped(proc, group=True):  # a failing check leaves no sweep behind
        deadline = time.time() + 300
        checkpoints = []
        while time.time() < deadline and not checkpoints:
            time.sleep(0.5)
            checkpoints = list(out.glob("trials/*/checkpoints/ckpt_*.json"))
        assert checkpoints, "no checkpoint was written in time"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        saved, budget_reached = {}, []
        for trial in make_trials("fig4a", 1):
            metrics = trial_dir(out, trial) / "metrics.csv"
            checkpointed = list((trial_dir(out, trial) / "checkpoints").glob("ckpt_*.json"))
            saved[trial.name] = metrics.read_text().splitlines()[:2] if metrics.exists() and checkpointed else []
            budget_reached.append(metrics.exists() and metrics.read_text().splitlines()[-1].split(",")[1] == "600")
        assert not all(budget_reached), "the sweep finished before it was killed: nothing was resumed"
        assert main(["experiment", "fig4a", "--seeds", "1", "--workers", "2", "--frames", "600", "--out", str(out),
                     *TINY_SET, "--set=checkpoint_every_epochs=1"]) == 0  # fmt: skip
        for trial in make_trials("fig4a", 1):
            rows = (trial_dir(out, trial) / "metrics.csv").read_text().splitlines()
            assert rows[-1].split(",")[1] == "600"  # reached its budget
            if len(saved[trial.name]) == 2:  # tested and checkpointed: resumed, that row (and wall time) kept
                assert rows[:2] == saved[trial.name]
        assert not list(out.glob("trials/*/checkpoints/*.tmp*"))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="workers follow their parent on Linux")
@pytest.mark.parametrize("signal_name", ["SIGTERM", "SIGINT"])
def test_workers_end_when_the_sweep_process_is_killed_alone(tmp_path, signal_name):
    """`kill PID` (or `kill -INT PID`) of the sweep, not its process group, must neither leave workers training on
    nor keep the sweep waiting for them."""
    import os
    import signal
    import subprocess
    import time

    out = tmp_path / "fig4a"
    cmd = [sys.executable, "-m", "prosthetic_grasp.cli", "experiment", "fig4a", "--seeds", "1", "--workers", "2",
           "--frames", "100000", "--out", str(out), *TINY_SET]  # fmt: skip
    # (a process started by one that ignores SIGINT inherits the ignoring, as a shell's `cmd &` does: start the
    # sweep as a terminal would, with SIGINT at its default)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # fmt: skip
    deadline = time.time() + 300
    while time.time() < deadline and len(list(out.glob("trials/*/metrics.csv"))) < 2:
        time.sleep(0.5)

    def children() -> list[int]:
        pids = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == proc.pid:
                pids.append(int(stat.parent.name))
        return pids

    workers = children()
    assert workers, "the sweep started no workers"
    os.kill(proc.pid, getattr(signal, signal_name))
    try:
        try:
            proc.wait(timeout=60)  # its trials of 100,000 frames would take far longer
        except subprocess.TimeoutExpired:
            status = Path(f"/proc/{proc.pid}/status").read_text()
            masks = {k: v for k, v in (line.split(":\t", 1) for line in status.splitlines() if ":\t" in line)
                     if k in ("State", "SigIgn", "SigBlk", "SigCgt", "Threads")}  # fmt: skip
            raise AssertionError(f"the sweep is still running 60 s after {signal_name}: {masks}") from None
        deadline = time.time() + 30
        while time.time() < deadline and any(Path(f"/proc/{pid}").exists() for pid in workers):
            time.sleep(0.2)
        alive = [pid for pid in workers if Path(f"/proc/{pid}").exists() and "zombie" not in _state(pid)]
        assert not alive, f"workers {alive} outlived the sweep"
    finally:  # a failing check leaves nothing training on
        if proc.poll() is None:
            proc.kill()
        for pid in workers:
            if Path(f"/proc/{pid}").exists() and "zombie" not in _state(pid):
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/status").read_text().split("State:")[1].split("\n")[0].lower()
    except (OSError, IndexError):
        return "zombie"


def test_a_failing_job_ends_the_pool_at_once():
    """One job's error reaches the caller without waiting for the others (here: a minute's sleep each)."""
    import time

    from prosthetic_grasp.experiments.studies.process_pool import map_in_processes

    start = time.monotonic()
    with pytest.raises(ValueError, match="non-negative"):
        map_in_processes(time.sleep, [(60,), (-1,), (60,)], workers=2)
    assert time.monotonic() - start < 45


def test_a_study_registered_beside_the_figures_plans_prepares_and_reports(tmp_path, monkeypatch):
    """The experiment command runs any registered study (study.Study): its plan's trials, its preparation before
    any trial trains, its own report after; the sweep's table and figure come with it."""
    from prosthetic_grasp.experiments.studies import experiment
    from prosthetic_grasp.experiments.studies.study import Plan, StudyReport
    from prosthetic_grasp.experiments.studies.sweeps import Trial

    calls = []

    class TwoSeedsOfOneSetting:
        name = "toy"

        def plan(self, seeds, base, checkpoint):
            return Plan([Trial("toy", (), seed) for seed in range(seeds)], {**base, "beta": 0.5}, base)

        def prepare(self, out, plan, sources, workers, progress):
            calls.append(("prepare", (out / "trials").exists()))
            return StudyReport()

        def settle(self, out, plan):
            calls.append(("settle", len(plan.trials)))
            return plan

        def report(self, out, plan):
            done = [t.name for t in plan.trials if (trial_dir(out, t) / "policy.pt").exists()]
            calls.append(("report", done))
            return StudyReport(summary={"finished": done})

    monkeypatch.setitem(experiment.STUDIES, "toy", TwoSeedsOfOneSetting())
    base = {"frames": 200, "learning_starts": 100, "epoch_frames": 100, "test_every_epochs": 1, "test_episodes": 1,
            "hidden": 32, "buffer_size": 5000, "batch_size": 32}  # fmt: skip
    report = experiment.run_experiment("toy", 2, base=base, out=tmp_path / "toy", workers=1, progress=False)
    assert calls == [("prepare", False), ("settle", 2), ("report", ["toy-seed0", "toy-seed1"])]
    assert report.finished == 2 and report.held_out == {"finished": ["toy-seed0", "toy-seed1"]}
    saved = json.loads((tmp_path / "toy" / "trials" / "toy-seed1" / "config.json").read_text())
    assert saved["beta"] == 0.5 and saved["seed"] == 1  # the plan's base, each trial's seed
    assert json.loads((tmp_path / "toy" / "sweep.json").read_text())["base"] == base  # the request, as asked


def test_a_trial_is_matched_by_what_it_learns_not_by_its_preset_label():
    from prosthetic_grasp.env.options import WORLDS
    from prosthetic_grasp.experiments.studies.sweeps import _learning_config
    from prosthetic_grasp.experiments.training.config import make_config

    by_hand = make_config("prosthesis", subjects="01,02", seed=1, lr=1e-4).as_dict()  # train --preset prosthesis
    in_study = make_config("human", **WORLDS["prosthesis"], subjects="01,02", seed=1, lr=1e-4).as_dict()
    assert by_hand["preset"] != in_study["preset"]
    assert _learning_config(by_hand) == _learning_config(in_study)
    assert _learning_config(by_hand) != _learning_config({**by_hand, "lr": 3e-4})
