"""Training runs: determinism, exact resume, SIGKILL safety, corrupt checkpoints, CLI errors, evaluation."""

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import reaped, run_cli

from prosthetic_grasp.cli import main
from prosthetic_grasp.experiments.training.checkpoint import list_checkpoints, load_checkpoint
from prosthetic_grasp.experiments.training.config import make_config
from prosthetic_grasp.experiments.training.trainer import Trainer

TINY = dict(
    frames=600, learning_starts=100, epoch_frames=100, test_every_epochs=2, test_episodes=1,
    checkpoint_every_epochs=2, buffer_size=5000, hidden=32, batch_size=32,
)  # fmt: skip
TINY_FLAGS = [f"--{k.replace('_', '-')}={v}" for k, v in TINY.items()]


def _params(trainer):
    return torch.cat([p.detach().flatten() for p in trainer.agent.policy.parameters()])


def _policy_file_params(path):
    state = torch.load(path, weights_only=False)["policy"]
    return torch.cat([v.flatten() for v in state.values()])


def test_same_seed_gives_identical_parameters(tmp_path):
    a = Trainer(make_config(seed=3, **TINY), tmp_path / "a")
    b = Trainer(make_config(seed=3, **TINY), tmp_path / "b")
    a.run(progress=False)
    b.run(progress=False)
    assert torch.equal(_params(a), _params(b))
    assert [r["test_return"] for r in a.metrics] == [r["test_return"] for r in b.metrics]
    c = Trainer(make_config(seed=4, **TINY), tmp_path / "c")
    c.run(progress=False)
    assert not torch.equal(_params(a), _params(c))


def test_resume_from_the_middle_finishes_bit_for_bit_like_the_uninterrupted_run(tmp_path, monkeypatch):
    full = Trainer(make_config(seed=1, **TINY), tmp_path / "full")
    full.run(progress=False)

    first = Trainer(make_config(seed=1, **TINY), tmp_path / "split")
    collect = first.collector.collect

    def interrupted(*args, **kwargs):
        if first.frames == 450:
            raise KeyboardInterrupt  # Ctrl-C between the checkpoints at 400 and 600 frames
        collect(*args, **kwargs)

    monkeypatch.setattr(first.collector, "collect", interrupted)
    with pytest.raises(KeyboardInterrupt):
        first.run(progress=False)
    # Scramble every global RNG: resume must restore what it needs.
    random.seed(99), np.random.seed(99), torch.manual_seed(99)
    second = Trainer(make_config(seed=1, **TINY), tmp_path / "split")
    assert second.resume() and second.frames == 400
    second.run(progress=False)
    assert torch.equal(_params(full), _params(second))
    assert full.rollout_buffer.size == second.rollout_buffer.size
    np.testing.assert_array_equal(full.rollout_buffer.obs, second.rollout_buffer.obs)
    strip = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in full.metrics]
    assert strip == [{k: v for k, v in r.items() if k != "wall_time_s"} for r in second.metrics]


def _interrupted_run(run_dir, monkeypatch, at: int = 450, **changes):
    """A TINY run stopped by Ctrl-C at `at` frames (checkpoints every 200 frames before it)."""
    t = Trainer(make_config(seed=0, **{**TINY, **changes}), run_dir)
    collect = t.collector.collect

    def interrupted(*args, **kwargs):
        if t.frames == at:
            raise KeyboardInterrupt
        collect(*args, **kwargs)

    monkeypatch.setattr(t.collector, "collect", interrupted)
    with pytest.raises(KeyboardInterrupt):
        t.run(progress=False)
    return t


def test_checkpoint_holds_everything_and_a_corrupt_one_falls_back(tmp_path, monkeypatch, capsys):
    _interrupted_run(tmp_path / "run", monkeypatch)
    ckpts = list_checkpoints(tmp_path / "run")
    assert [c.name for c in ckpts] == ["ckpt_0000000400.pt", "ckpt_0000000200.pt"]
    state = load_checkpoint(ckpts[0])
    for key in ("agent", "rollout_buffer", "expert_buffer", "segments", "normalizer", "rng", "python_rng",
                "numpy_rng", "torch_rng", "streams", "counters", "versions"):  # fmt: skip
        assert key in state
    assert {"value", "value_target", "q", "policy", "v_opt", "q_opt", "pi_opt", "generator"} <= set(state["agent"])
    meta = json.loads(ckpts[0].with_suffix(".json").read_text())
    assert meta["versions"]["torch"] == torch.__version__.split("+")[0] or meta["versions"]["torch"]
    # Truncate the newest: resume reports it in one line and takes the previous one.
    data = ckpts[0].read_bytes()
    ckpts[0].write_bytes(data[: len(data) // 2])
    again = Trainer(make_config(seed=0, **TINY), tmp_path / "run")
    assert again.resume()
    assert again.frames == load_checkpoint(ckpts[1])["counters"]["frames"] == 200
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ckpts[0].name in err[0] and "corrupt" in err[0]


def test_a_checkpoint_writes_only_the_transitions_since_the_last_one(tmp_path, monkeypatch):
    run = tmp_path / "run"
    t = _interrupted_run(run, monkeypatch, at=650, frames=1000)
    segments = sorted((run / "checkpoints" / "segments").glob("rollout_buffer_*.npz"))
    assert [s.name for s in segments] == [f"rollout_buffer_{a:010d}_{b:010d}.npz" for a, b in
                                          ((0, 200), (200, 400), (400, 600))]  # fmt: skip
    per_transition = 4 * (2 * t.rollout_buffer.obs.shape[1] + t.rollout_buffer.action.shape[1] + 2)  # float32
    for s in segments:  # 200 transitions each, plus the archive's headers
        assert 200 * per_transition <= s.stat().st_size <= 200 * per_transition + 2_000
    sizes = [c.stat().st_size for c in reversed(list_checkpoints(run))]  # 200, 400, 600 frames
    assert max(sizes) - min(sizes) < 20_000  # the checkpoint itself does not grow with the buffers
    assert max(sizes) < 2_000_000  # networks, optimizers, environment states: no transitions, no compiled model
    # A missing segment of the newest checkpoint: one line, and the previous checkpoint, which does not need it.
    segments[-1].unlink()
    again = Trainer(make_config(seed=0, **{**TINY, "frames": 1000}), run)
    assert again.resume() and again.frames == 400


def test_a_damaged_segment_that_every_checkpoint_needs_restarts_the_run_with_a_warning(tmp_path, monkeypatch,
                                                                                        capsys):  # fmt: skip
    run = tmp_path / "run"
    _interrupted_run(run, monkeypatch)
    first = run / "checkpoints" / "segments" / "expert_buffer_0000000000_0000000200.npz"
    data = bytearray(first.read_bytes())
    data[len(data) // 2] ^= 0xFF
    first.write_bytes(bytes(data))
    again = Trainer(make_config(seed=0, **TINY), run)
    assert not again.resume()  # nothing silently wrong: no checkpoint is used
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("expert_buffer_0000000000_0000000200.npz" in line for line in err)


def test_a_finished_run_keeps_one_checkpoint_and_extends_its_budget_bit_for_bit(tmp_path):
    longer = Trainer(make_config(seed=1, **{**TINY, "frames": 1000}), tmp_path / "longer")
    longer.run(progress=False)
    run = tmp_path / "run"
    assert main(["train", "--no-progress", "--seed", "1", *TINY_FLAGS, "--out", str(run)]) == 0
    assert [c.name for c in list_checkpoints(run)] == ["ckpt_0000000600.pt"]
    assert len(list((run / "checkpoints" / "segments").glob("*.npz"))) == 6  # 3 checkpoints x 2 buffers, once
    assert main(["train", "--no-progress", "--resume", str(run), "--frames", "1000"]) == 0
    assert torch.equal(_params(longer), _policy_file_params(run / "policy.pt"))
    rows = [line.split(",")[:13] for line in (run / "metrics.csv").read_text().splitlines()]
    assert rows == [line.split(",")[:13] for line in (tmp_path / "longer" / "metrics.csv").read_text().splitlines()]


@pytest.mark.xdist_group("processes")  # starts processes of its own: never beside another such test
def test_training_process_killed_at_a_random_moment_resumes_and_matches(tmp_path):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    reference = tmp_path / "reference"  # the uninterrupted run, here: the trainer sets its own threads and seeds
    Trainer(make_config(seed=2, **TINY), reference).run(progress=False)
    cmd = [sys.executable, "-m", "prosthetic_grasp.cli", "train", "--no-progress", "--seed", "2", *TINY_FLAGS]
    run = tmp_path / "killed"
    proc = subprocess.Popen([*cmd, "--out", str(run)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with reaped(proc):  # a failing check leaves no training behind
        deadline = time.time() + 60
        while not (run / "config.json").exists() and time.time() < deadline:
            time.sleep(0.05)
        time.sleep(random.Random(os.getpid()).uniform(0.0, 4.0))  # somewhere inside the run
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        for ckpt in list_checkpoints(run):  # whatever survived is valid, or it is skipped with a warning
            if ckpt.with_suffix(".json").exists():
                load_checkpoint(ckpt)
        resume = [sys.executable, "-m", "prosthetic_grasp.cli", "train", "--no-progress", "--resume", str(run)]
        done = subprocess.run(resume, env=env, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        assert torch.equal(_policy_file_params(reference / "policy.pt"), _policy_file_params(run / "policy.pt"))
        assert not [p for p in run.rglob(".*") if p.is_file()]  # no half-written temporary files left


@pytest.mark.parametrize(
    "flags,needle",
    [
        (["--beta", "1.5"], "beta=1.5"),
        (["--beta", "-0.1"], "beta=-0.1"),
        (["--obs-set", "O9"], "unknown obs_set 'O9'; choose one of O0"),
        (["--start-radius", "0.4,0.3"], "start_radius=(0.4, 0.3) must be a (low, high) pair"),
        (["--preset", "turbo"], "unknown preset 'turbo'"),
        (["--lr", "0"], "lr=0.0"),
        (["--lr=-1e-3"], "lr=-0.001"),
        (["--frames", "0"], "frames=0"),
        (["--episodes", "0"], "episodes=0"),
        (["--no-such-field", "3"], "unrecognized arguments: --no-such-field"),
        (["--collector", "threads"], "unknown collector 'threads'; choose one of inline, process"),
    ],
)
def test_bad_config_is_one_line_exit_2_before_any_work(tmp_path, flags, needle):
    out = tmp_path / "run"
    proc = run_cli("train", "--out", str(out), *flags)
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.xdist_group("processes")  # starts processes of its own: never beside another such test
def test_collection_in_a_second_process_is_reproducible_and_resumes_bit_for_bit(tmp_path, monkeypatch):
    """--collector process: the same schedule of gradient steps as the inline loop, every run of a seed alike,
    and a run stopped between checkpoints finishes exactly like the uninterrupted one."""
    import multiprocessing

    inline = Trainer(make_config(seed=1, **TINY), tmp_path / "inline")
    inline.run(progress=False)
    full = Trainer(make_config(seed=1, collector="process", **TINY), tmp_path / "full")
    full.run(progress=False)
    assert full.agent.updates == inline.agent.updates and full.frames == inline.frames
    assert full.rollout_buffer.added == inline.rollout_buffer.added
    assert not torch.equal(_params(full), _params(inline))  # it acts one update behind: another trajectory
    assert not multiprocessing.active_children()  # the second process is gone

    first = Trainer(make_config(seed=1, collector="process", **TINY), tmp_path / "split")
    iteration = first._iteration

    def interrupted():
        if first.frames == 450:
            raise KeyboardInterrupt
        iteration()

    monkeypatch.setattr(first, "_iteration", interrupted)
    with pytest.raises(KeyboardInterrupt):
        first.run(progress=False)
    assert not multiprocessing.active_children()
    random.seed(99), np.random.seed(99), torch.manual_seed(99)
    second = Trainer(make_config(seed=1, collector="process", **TINY), tmp_path / "split")
    assert second.resume() and second.frames == 400
    second.run(progress=False)
    assert torch.equal(_params(full), _params(second))
    np.testing.assert_array_equal(full.rollout_buffer.obs, second.rollout_buffer.obs)
    np.testing.assert_array_equal(full.expert_buffer.action, second.expert_buffer.action)
    strip = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in full.metrics]
    assert strip == [{k: v for k, v in r.items() if k != "wall_time_s"} for r in second.metrics]


def test_a_failure_in_the_second_process_is_raised_in_the_trainer_with_its_traceback():
    from prosthetic_grasp.experiments.training.collection import ActorProcess, ActorStart

    policy = torch.nn.Linear(2, 2)
    start = ActorStart(config=make_config(), streams=b"not a pickle", starts_rng={}, normalizer={},
                       generator=torch.Generator().get_state())  # fmt: skip
    actor = ActorProcess(start, policy)
    try:
        with pytest.raises(RuntimeError, match="(?s)the collecting process failed.*UnpicklingError"):
            actor.collect(policy, 1, 1)
            actor.receive()
    finally:
        actor.close()


def test_a_second_process_needs_a_core_of_its_own(monkeypatch):
    from prosthetic_grasp.experiments.training import config as config_module
    from prosthetic_grasp.experiments.training.config import ConfigError

    monkeypatch.setattr(config_module, "usable_cores", lambda: 2)
    with pytest.raises(ConfigError, match=r"torch_threads=2, and this machine has 2 core\(s\): use torch_threads=1"):
        make_config(collector="process", torch_threads=2)
    monkeypatch.setattr(config_module, "usable_cores", lambda: 1)
    with pytest.raises(ConfigError, match="has 1 core\\(s\\): use collector=inline"):
        make_config(collector="process")
    make_config(collector="inline")


def test_existing_run_is_not_overwritten_without_resume(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--no-progress", "--out", str(out), *TINY_FLAGS]) == 0
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    assert main(["train", "--no-progress", "--out", str(out), *TINY_FLAGS]) == 2
    assert "--resume" in capsys.readouterr().err
    assert before == {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    # The run directory has what a user looks for.
    for name in ("config.json", "metrics.csv", "learning_curve.png", "policy.pt", "best_policy.pt"):
        assert (out / name).exists(), name
    assert list((out / "tensorboard").iterdir())
    # evaluate reads it.
    assert main(["evaluate", str(out), "--episodes", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(result) == {"success_rate", "mean_return", "episodes", "transport"} and result["episodes"] == 2
    assert main(["evaluate", str(tmp_path / "nothing")]) == 2


def test_nan_loss_stops_with_a_named_error_keeping_the_last_checkpoint(tmp_path, monkeypatch):
    from prosthetic_grasp.agent.sac import TrainingDivergedError

    t = Trainer(make_config(seed=0, **TINY), tmp_path / "run")
    original = t.agent.losses

    def poisoned(batch):
        losses = original(batch)
        if t.frames > 450:
            losses["loss_q"] = losses["loss_q"] * float("nan")
        return losses

    monkeypatch.setattr(t.agent, "losses", poisoned)
    with pytest.raises(TrainingDivergedError):
        t.run(progress=False)
    ckpts = list_checkpoints(tmp_path / "run")
    assert ckpts and load_checkpoint(ckpts[0])["counters"]["frames"] == 400


def test_an_episode_whose_physics_diverges_ends_there_and_training_goes_on(tmp_path, monkeypatch, capsys):
    """A world that MuJoCo cannot integrate in one episode (a heavy box pinched at an edge) ends that episode
    as a failure; the run finishes, and the transitions before it are kept."""
    from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError, ProstheticGraspEnv

    t = Trainer(make_config(seed=0, **TINY), tmp_path / "run")
    agent_env, step, calls = t.agent_stream.env, ProstheticGraspEnv.step, [0]

    def diverging_once(env, action):
        calls[0] += env is agent_env
        if env is agent_env and calls[0] == 150:
            raise PhysicsDivergenceError("MuJoCo found NaN in control step 150")
        return step(env, action)

    monkeypatch.setattr(ProstheticGraspEnv, "step", diverging_once)
    t.run(progress=False)
    assert t.diverged_episodes == 1 and t.frames == TINY["frames"]
    assert t.rollout_buffer.added == TINY["frames"] - 1  # every agent step but the one that diverged
    assert "an episode diverged and ends there (MuJoCo found NaN in control step 150)" in capsys.readouterr().err
    assert load_checkpoint(list_checkpoints(tmp_path / "run")[0])["counters"]["diverged_episodes"] == 1


@pytest.mark.slow
def test_shortened_paper_run_learns_to_grasp_far_more_often_than_random(tmp_path):
    from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
    from prosthetic_grasp.experiments.rollout import run_episodes
    from prosthetic_grasp.experiments.training.trained_policy import TrainedPolicy
    from prosthetic_grasp.expert import RandomPolicy

    out = tmp_path / "run"
    assert main(["train", "--no-progress", "--out", str(out), "--frames", "30000", "--seed", "0"]) == 0
    env = ProstheticGraspEnv()
    learned = run_episodes(env, TrainedPolicy.from_file(out / "best_policy.pt"), 30, seed=777, progress=False)
    random_policy = run_episodes(env, RandomPolicy(seed=0), 30, seed=777, progress=False)
    assert learned.success_rate >= random_policy.success_rate + 0.5
    assert Path(out / "learning_curve.png").stat().st_size > 1000


def test_figure_commands_from_a_run(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--no-progress", "--out", str(out), *TINY_FLAGS]) == 0
    assert main(["figure", "state-space", str(out), "--episodes", "2"]) == 0
    assert (out / "fig3_state_space.png").stat().st_size > 1000
    # A policy trained for 600 frames never grasps: the frames figure says so in one line.
    assert main(["figure", "frames", str(out), "--checkpoint", "final"]) == 2
    assert "succeeded in none" in capsys.readouterr().err
    assert main(["figure", "frames", str(tmp_path / "missing")]) == 2


def test_a_run_directory_is_trained_by_one_process_at_a_time(tmp_path, capsys):
    from prosthetic_grasp.experiments.training.run_dir import RunInUseError

    first = Trainer(make_config(seed=0, **TINY), tmp_path / "run")
    first.lock()
    (tmp_path / "run" / "config.json").write_text(json.dumps(first.config.as_dict()))
    second = Trainer(make_config(seed=0, **TINY), tmp_path / "run")
    with pytest.raises(RunInUseError, match=f"being trained by pid {os.getpid()}"):
        second.resume()
    proc = run_cli("train", "--resume", str(tmp_path / "run"))
    assert proc.returncode == 2 and "is being trained by pid" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    first.unlock()  # as at the end of its run, or of its process
    assert second.resume() is False


def test_out_that_is_a_file_is_one_line_exit_2(tmp_path):
    target = tmp_path / "notes.txt"
    target.write_text("keep me")
    proc = run_cli("train", "--out", str(target), "--frames", "10")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "is a file; choose another --out" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert target.read_text() == "keep me"


def test_resume_with_a_broken_config_json_is_one_line_exit_2(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text('{"seed": 0,')
    proc = run_cli("train", "--resume", str(run))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "config.json is not a readable JSON config" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert (run / "config.json").read_text() == '{"seed": 0,'


def test_a_checkpoint_path_that_is_a_directory_is_skipped_with_a_warning(tmp_path, capsys):
    t = Trainer(make_config(seed=0, **TINY), tmp_path / "run")
    t.run(progress=False)
    newest = sorted((tmp_path / "run" / "checkpoints").glob("ckpt_*.pt"))[-1]
    bogus = newest.with_name("ckpt_9999999999.pt")
    bogus.mkdir()
    (bogus.with_suffix(".json")).write_text("{}")
    again = Trainer(make_config(seed=0, **TINY), tmp_path / "run")
    assert again.resume()
    err = capsys.readouterr().err
    assert "corrupt checkpoint skipped" in err and "not a file" in err
    assert again.frames == t.frames
    again.run(progress=False)  # the end of the run prunes checkpoints: the directory is none, and is left alone
    assert bogus.is_dir() and [p for p in list_checkpoints(tmp_path / "run") if p.is_file()] == [newest]


def test_a_diverging_critic_is_reported_once(tmp_path, capsys):
    from prosthetic_grasp.experiments.training.records.q_watchdog import QWatchdog, q_bound

    t = Trainer(make_config(seed=0, **TINY), tmp_path / "run")
    assert q_bound(t.config) == pytest.approx(2 * 5.0 / (1 - 0.99))
    watchdog = QWatchdog()
    watchdog.updated(t, {"loss_pi": -10.0})
    assert capsys.readouterr().err == ""
    for q in (2e3, 1e15):
        watchdog.updated(t, {"loss_pi": -q})
    err = capsys.readouterr().err
    assert err.count("warning:") == 1 and "critic is diverging" in err and "2e+03" in err


def test_tests_run_fresh_episodes_unless_the_same_are_asked_for(tmp_path, monkeypatch):
    from prosthetic_grasp.experiments.training import trainer as trainer_module

    seeds = []
    real = trainer_module.scored_episode
    monkeypatch.setattr(trainer_module, "scored_episode",
                        lambda env, policy, seed: seeds.append(seed) or real(env, policy, seed))  # fmt: skip
    for same in (False, True):
        seeds.clear()
        t = Trainer(make_config(seed=3, **{**TINY, "test_episodes": 2}, test_same_episodes=same), tmp_path / str(same))
        t.test(), t.test()
        assert len(set(seeds)) == (2 if same else 4) and seeds[:2] == [seeds[0], seeds[0] + 1]
    assert make_config("daily").test_same_episodes and not make_config("paper").test_same_episodes


def test_a_run_directory_without_file_locks_says_so(tmp_path, monkeypatch, capsys):
    import builtins

    from prosthetic_grasp.experiments.training.run_dir import lock_run_dir

    real_import = builtins.__import__

    def no_fcntl(name, *args, **kwargs):
        if name == "fcntl":
            raise ImportError("no fcntl here")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_fcntl)
    lock_run_dir(tmp_path / "run", "pid 1").close()
    assert "no fcntl file locks" in capsys.readouterr().err


def test_checkpoints_of_older_versions_name_the_stream_class_where_it_was():
    import pickle

    from prosthetic_grasp.experiments.training.collection import Stream
    from prosthetic_grasp.experiments.training.compat import read_streams

    for module in ("prosthetic_grasp.experiments.training", "prosthetic_grasp.experiments.training.trainer"):
        for name in ("_Stream", "Stream"):
            assert read_streams(f"c{module}\n{name}\n.".encode()) is Stream  # the GLOBAL an old pickle holds
    assert read_streams(pickle.dumps(("a", 1))) == ("a", 1)
