"""Behaviour pinned against committed golden files, so a refactor that changes what the package computes fails here.

Short runs of the paper and fast presets (their metrics.csv, every column but the wall time) and the paper
expert's episodes on both transports (return, length, outcome and the last closure and distance of each) are
compared with tests/data/golden/. After a change that is meant to alter behaviour, rewrite them with
`PG_UPDATE_GOLDEN=1 pytest tests/test_behaviour_golden.py` and say why in the commit.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import pytest

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.rollout import run_episode
from prosthetic_grasp.experiments.training.config import make_config
from prosthetic_grasp.experiments.training.trainer import Trainer
from prosthetic_grasp.expert import scripted_policy

GOLDEN = Path(__file__).parent / "data" / "golden"
UPDATE = os.environ.get("PG_UPDATE_GOLDEN") == "1"
RELATIVE_TOLERANCE = 1e-4  # floating point of another CPU's vector units; a behaviour change moves far more
LOSS_TOLERANCE = 5e-2
"""The epoch's mean losses (loss_v, loss_q, loss_pi), relative: torch's matrix kernels round differently from one CPU
to another, and hundreds of gradient steps carry it on (an AMD EPYC against the golden files, made on another
machine: 1.3e-2 at most, every count, return and success the same). The outcomes pin the behaviour; the losses
catch a change in what is learned, which moves them by far more."""
SHORT_RUN = dict(frames=600, learning_starts=100, epoch_frames=100, test_every_epochs=2, test_episodes=2,
                 checkpoint_every_epochs=6, buffer_size=5000, hidden=32, batch_size=32, seed=3)  # fmt: skip


def _check(name: str, rows: list[dict[str, str]]) -> None:
    path = GOLDEN / name
    if UPDATE:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(rows, indent=1) + "\n")
    expected = json.loads(path.read_text())
    assert len(rows) == len(expected), f"{name}: {len(rows)} rows, golden {len(expected)}"
    for i, (got, want) in enumerate(zip(rows, expected, strict=True)):
        assert got.keys() == want.keys(), f"{name} row {i}: columns {sorted(got)} against {sorted(want)}"
        for key, value in want.items():
            a, b = got[key], value
            tolerance = LOSS_TOLERANCE if key.startswith("loss_") else RELATIVE_TOLERANCE
            try:
                same = math.isclose(float(a), float(b), rel_tol=tolerance, abs_tol=1e-6)
            except ValueError:
                same = a == b
            assert same, f"{name} row {i}, {key}: {a} against golden {b}"


@pytest.mark.parametrize("preset", ["paper", "fast"])
def test_a_short_run_of_each_preset_learns_as_it_did(tmp_path, preset):
    trainer = Trainer(make_config(preset, **SHORT_RUN), tmp_path / "run")
    trainer.run(progress=False)
    with open(tmp_path / "run" / "metrics.csv", newline="") as f:
        rows = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in csv.DictReader(f)]
    _check(f"{preset}_metrics.json", rows)


@pytest.mark.parametrize("transport", ["min_jerk", "human"])
def test_the_experts_episodes_on_each_transport_end_as_they_did(transport):
    env = ProstheticGraspEnv(EnvOptions(transport=transport))
    policy = scripted_policy("expert", env.action_space.shape[0], seed=0)
    rows = []
    for seed in range(4):
        e = run_episode(env, policy, seed)
        rows.append({"seed": str(seed), "return": f"{e.episode_return:.6g}", "length": str(e.length),
                     "outcome": e.outcome, "closure": f"{e.closure[-1]:.6g}",
                     "distance": f"{e.normalized_distance[-1]:.6g}"})  # fmt: skip
    env.close()
    _check(f"expert_{transport}.json", rows)
