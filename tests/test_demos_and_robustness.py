"""Minari demonstration datasets round-trip into the expert buffer; the robustness grid from the command line."""

import json

import numpy as np
import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.datasets.demos import demo_transitions, open_dataset, record_demos
from prosthetic_grasp.experiments.studies.robustness import GRID, expert_policy, robustness_grid
from prosthetic_grasp.experiments.training.config import make_config
from prosthetic_grasp.experiments.training.trainer import Trainer
from prosthetic_grasp.expert import ScriptedExpert

TINY = {"frames": 400, "learning_starts": 200, "epoch_frames": 200, "test_every_epochs": 1, "test_episodes": 1,
        "batch_size": 16, "buffer_size": 5000}  # fmt: skip


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("demos")
    return record_demos(root, 3, 40, EnvOptions(obs_set="O0"), progress=False)


def test_dataset_holds_the_experts_episodes_and_metadata(dataset):
    meta = open_dataset(dataset).storage.metadata
    assert meta["total_episodes"] == 3 and meta["episode_seeds"] == [40, 42]
    assert meta["expert_success_rate"] == 1.0
    # What is saved is what the expert did: replay the same seeds live.
    arrays, _ = demo_transitions(dataset)
    env, expert = ProstheticGraspEnv(), ScriptedExpert()
    live = []
    for seed in (40, 41, 42):
        obs, info = env.reset(seed=seed)
        done = False
        while not done:
            action = expert(obs, info)
            next_obs, reward, terminated, truncated, info = env.step(action)
            live.append((obs, action, reward, next_obs, terminated))
            obs, done = next_obs, terminated or truncated
    assert len(live) == len(arrays["obs"])
    assert np.array_equal(np.array([t[0] for t in live]), arrays["obs"])
    assert np.array_equal(np.array([t[1] for t in live]), arrays["action"])
    assert np.array_equal(np.array([t[2] for t in live]), arrays["reward"])
    assert np.array_equal(np.array([t[3] for t in live]), arrays["next_obs"])


def test_training_fills_the_expert_buffer_from_the_dataset(dataset, tmp_path):
    arrays, _ = demo_transitions(dataset)
    trainer = Trainer(make_config(expert_dataset=str(dataset), **TINY), tmp_path / "run")
    n = len(arrays["obs"])
    buf = trainer.expert_buffer
    assert buf.size == n
    assert np.array_equal(buf.obs[:n], arrays["obs"].astype(np.float32))
    assert np.array_equal(buf.next_obs[:n], arrays["next_obs"].astype(np.float32))
    assert np.array_equal(buf.action[:n], arrays["action"])
    assert np.array_equal(buf.reward[:n], arrays["reward"].astype(np.float32))
    trainer.run(progress=False)
    assert trainer.expert_episodes == 0 and buf.size == n  # no live expert steps


def test_demos_cli_and_bad_input(tmp_path, capsys):
    assert main(["demos", "--episodes", "2", "--out", str(tmp_path), "--obs-set", "O3"]) == 0
    assert "expert success rate 100.0%" in capsys.readouterr().out
    assert main(["demos", "--episodes", "2", "--out", str(tmp_path), "--obs-set", "O3"]) == 2  # nothing overwritten
    assert "already holds a dataset" in capsys.readouterr().err
    assert main(["train", "--expert-dataset", str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    assert "holds 4 observations" in capsys.readouterr().err
    assert main(["train", "--expert-dataset", str(tmp_path / "none"), "--out", str(tmp_path / "r")]) == 2


def test_robustness_grid_measures_both_policies_on_the_same_seeds():
    rows = robustness_grid(EnvOptions(obs_set="O5"), {"expert": lambda n: ScriptedExpert(n_actions=n)}, 2, 7,
                           families=["actuator_strength", "object_mass"], progress=False)  # fmt: skip
    assert [(r["family"], r["level"]) for r in rows] == [("nominal", 0)] + [
        (f, lv) for f in ("actuator_strength", "object_mass") for lv in (1, 2, 3)
    ]
    assert rows[0]["success_rate"] == 1.0
    weakest = next(r for r in rows if r["family"] == "actuator_strength" and r["level"] == 3)
    assert weakest["label"] == GRID["actuator_strength"][2][0]


@pytest.mark.xdist_group("processes")  # starts processes of its own: never beside another such test
def test_the_grid_in_two_processes_equals_it_in_one_and_resumes_from_its_cells(tmp_path):
    families, policies = ["object_mass", "obs_delay"], {"expert": expert_policy()}
    one = robustness_grid(EnvOptions(obs_set="O5"), policies, 2, 3, families, progress=False)
    cells = tmp_path / "cells"
    two = robustness_grid(EnvOptions(obs_set="O5"), policies, 2, 3, families, progress=False, workers=2,
                          cells_dir=cells)  # fmt: skip
    assert one == two and len(list(cells.glob("*.json"))) == 7
    (cells / "object_mass-2.json").unlink()  # as if the grid was stopped before this cell
    kept = {p.name: p.stat().st_mtime_ns for p in cells.glob("*.json")}
    again = robustness_grid(EnvOptions(obs_set="O5"), policies, 2, 3, families, progress=False, cells_dir=cells)
    assert again == one and {p.name: p.stat().st_mtime_ns for p in cells.glob("*.json") if p.name in kept} == kept
    # Another grid (1 episode a cell) in the same folder: its cells are measured, not taken from the first.
    other = robustness_grid(EnvOptions(obs_set="O5"), policies, 1, 3, ["obs_delay"], progress=False,
                            cells_dir=cells)  # fmt: skip
    assert all(r["episodes"] == 1 for r in other)


def test_evaluate_robustness_cli(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "--no-progress", "--out", str(run), "--obs-set", "O5",
                 *[f"--{k.replace('_', '-')}={v}" for k, v in TINY.items()]]) == 0  # fmt: skip
    capsys.readouterr()
    argv = ["evaluate", str(run), "--robustness", "--families", "obs_delay", "--episodes", "1", "--json"]
    assert main(argv) == 0
    rows = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert {r["policy"] for r in rows} == {"trained", "expert"} and len(rows) == 8
    assert (run / "robustness.png").stat().st_size > 10_000 and (run / "robustness.json").exists()
    assert main(["evaluate", str(run), "--robustness", "--families", "wind"]) == 2
    assert "unknown perturbation family 'wind'" in capsys.readouterr().err
    for argv, needle in ((["--robustness", "--workers", "999"], "--workers 999 is more than the"),
                         (["--workers", "2"], "--workers needs --robustness")):  # fmt: skip
        assert main(["evaluate", str(run), *argv]) == 2
        assert needle in capsys.readouterr().err
