"""Shared test set-up: headless rendering and small helpers."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv  # noqa: E402


def rollout(env, policy, seed):
    """Run one episode; returns (return, final info, steps, terminated)."""
    obs, info = env.reset(seed=seed)
    total, steps, done, terminated = 0.0, 0, False, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        total += reward
        steps += 1
        done = terminated or truncated
    return total, info, steps, terminated


@pytest.fixture
def env():
    e = ProstheticGraspEnv()
    yield e
    e.close()


@pytest.fixture
def rng():
    return np.random.default_rng(0)
