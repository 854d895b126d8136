"""Shared test helpers. Rendering needs no MUJOCO_GL: the package chooses a headless backend itself."""

import contextlib
import io
import os
import signal
import subprocess
import traceback
from collections.abc import Iterator

import numpy as np
import pytest

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv


@contextlib.contextmanager
def reaped(proc: subprocess.Popen, group: bool = False) -> Iterator[subprocess.Popen]:
    """Kill `proc` (its whole process group when `group`, for a sweep and its workers) when the block is left,
    so a failing check leaves nothing training on."""
    try:
        yield proc
    finally:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            if group:
                os.killpg(proc.pid, signal.SIGKILL)
            elif proc.poll() is None:
                proc.kill()
        proc.wait()


def run_cli(*args: str) -> subprocess.CompletedProcess:
    """`prosthetic-grasp ARGS` run in this process: its exit code, stdout and stderr, as the console script would
    give them (an uncaught exception is exit 1 with its traceback on stderr). A test of what a command prints and
    returns without the cost of a fresh interpreter; tests/test_cli_flags.py checks the console script itself."""
    from prosthetic_grasp.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse's --help, --version and usage errors
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except Exception:
            traceback.print_exc()
            code = 1
    return subprocess.CompletedProcess(["prosthetic-grasp", *args], code, out.getvalue(), err.getvalue())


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


def random_residual_policy(obs_set: str = "O0", expert: str = "reach", seed: int = 1, **env_settings):
    """A residual policy with non-trivial weights and normalization fitted on two expert episodes, in the world
    of `obs_set` and `env_settings`; returns (policy, config)."""
    import torch

    from prosthetic_grasp.agent.networks import TanhGaussianPolicy
    from prosthetic_grasp.agent.normalization import ObservationNormalizer
    from prosthetic_grasp.experiments.rollout import run_episode
    from prosthetic_grasp.experiments.training.config import make_config
    from prosthetic_grasp.experiments.training.trained_policy import TrainedPolicy, policy_payload
    from prosthetic_grasp.experiments.training.trainer import make_env
    from prosthetic_grasp.expert.scripted_expert import make_expert

    config = make_config(residual=True, expert=expert, obs_set=obs_set, **env_settings)
    env = make_env(config)
    n_obs = env.observation_space.shape[0]
    torch.manual_seed(seed)
    policy = TanhGaussianPolicy(n_obs, 1, hidden=32, layers=2)
    for p in policy.parameters():
        p.data.normal_(0.0, 0.3)
    norm = ObservationNormalizer(n_obs)
    for episode in range(2):
        norm.update(np.array(run_episode(env, lambda obs, info: make_expert("reach").act(info), episode,
                                         record=True).observations))  # fmt: skip
    return TrainedPolicy(policy_payload(policy.state_dict(), norm, {**config.as_dict(), "hidden": 32})), config


@pytest.fixture
def env():
    e = ProstheticGraspEnv()
    yield e
    e.close()


@pytest.fixture
def rng():
    return np.random.default_rng(0)


def pytest_collection_modifyitems(config, items):
    """The tests that start processes of their own (one xdist group, run one after another on one worker) go
    first, so that with `-n 2` the other worker's many short tests fill the time beside them (longest first)."""
    items.sort(key=lambda item: item.get_closest_marker("xdist_group") is None)


def sac_settings(**changes):
    """The paper preset's update settings (`sac_settings` of its config, one action) with `changes` on top."""
    import dataclasses

    from prosthetic_grasp.experiments.training.config import make_config
    from prosthetic_grasp.experiments.training.trainer import sac_settings as from_config

    return dataclasses.replace(from_config(make_config()), **changes)
