"""A Stable-Baselines3 policy as a lab's controller, for the benchmark's state tasks:

    SB3_MODEL=docs/data/benchmark/sb3-sac/model.zip \
        prosthetic-grasp benchmark examples.sb3_controller:act --tasks Paper,Reach,Prosthesis,YCB,Robust

The model is loaded once per process from the file SB3_MODEL names (default: the SB3 SAC of the leaderboard,
trained by `python benchmarks/train_vs_sb3.py --to-target 100000 --test-every 2000 --seed 70 --peers sb3-h128
--save-model ...` on O0). It reads O0's 52 values: on the prosthesis tasks, whose observation appends the 6 touch
readings, it takes the first 52.
"""

import os
from functools import cache
from pathlib import Path

import numpy as np

DEFAULT = Path(__file__).resolve().parents[1] / "docs" / "data" / "benchmark" / "sb3-sac" / "model.zip"
N_OBS = 52  # O0


@cache
def model():  # noqa: ANN201 - an SB3 model
    from stable_baselines3 import SAC

    return SAC.load(os.environ.get("SB3_MODEL", str(DEFAULT)), device="cpu")


def act(obs):
    """The SB3 policy's deterministic action for the first 52 values of the observation."""
    action, _ = model().predict(np.asarray(obs)[:N_OBS], deterministic=True)
    return action
