"""Shared test helpers. Rendering needs no MUJOCO_GL: the package chooses a headless backend itself."""

import numpy as np
import pytest

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv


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


def make_batch(n=4, n_obs=3, seed=0, terminated=None, n_expert=None):
    """A random minibatch; with `n_expert`, its last n_expert samples are marked as the expert's."""
    from prosthetic_grasp.agent.replay_buffer import Batch

    rng = np.random.default_rng(seed)
    return Batch(
        rng.standard_normal((n, n_obs)).astype(np.float32),
        rng.uniform(-0.9, 0.9, (n, 1)).astype(np.float32),
        rng.uniform(0, 1, n).astype(np.float32),
        rng.standard_normal((n, n_obs)).astype(np.float32),
        np.zeros(n, np.float32) if terminated is None else np.asarray(terminated, np.float32),
        None if n_expert is None else np.arange(n) >= n - n_expert,
    )


@pytest.fixture
def env():
    e = ProstheticGraspEnv()
    yield e
    e.close()


@pytest.fixture
def rng():
    return np.random.default_rng(0)
