"""The grasping task as a `dm_env.Environment`, for dm_control and Acme users (the paper ran on dm_control).

A thin adapter over the one implementation, `ProstheticGraspEnv`: same physics, same randomness.
"""

from __future__ import annotations

from typing import Any

import dm_env
import numpy as np
from dm_env import specs

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv


class ProstheticGraspDmEnv(dm_env.Environment):
    """dm_env view of `ProstheticGraspEnv`: discount 0 on termination, 1 on truncation.

    Args:
        seed: seeds the first reset; later resets continue the same random stream.
        **env_kwargs: passed to `ProstheticGraspEnv` (obs_set, action_mode, ...).
    """

    def __init__(self, seed: int | None = None, **env_kwargs: Any) -> None:
        self.gym_env = ProstheticGraspEnv(**env_kwargs)
        self._seed = seed
        self._reset_next_step = True
        self.last_info: dict[str, Any] = {}

    def reset(self) -> dm_env.TimeStep:
        """Start an episode."""
        obs, self.last_info = self.gym_env.reset(seed=self._seed)
        self._seed = None
        self._reset_next_step = False
        return dm_env.restart(obs)

    def step(self, action: np.ndarray) -> dm_env.TimeStep:
        """One control step; starts a new episode after the last one ended, as dm_env prescribes."""
        if self._reset_next_step:
            return self.reset()
        obs, reward, terminated, truncated, self.last_info = self.gym_env.step(action)
        if terminated:
            self._reset_next_step = True
            return dm_env.termination(reward, obs)
        if truncated:
            self._reset_next_step = True
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def observation_spec(self) -> specs.Array:
        """The observation vector of the chosen set."""
        return specs.Array(self.gym_env.observation_space.shape, np.float64, name="observation")

    def action_spec(self) -> specs.BoundedArray:
        """Normalized finger velocity commands in [-1, 1]."""
        space = self.gym_env.action_space
        return specs.BoundedArray(space.shape, np.float32, space.low, space.high, name="action")

    def close(self) -> None:
        """Release the renderer."""
        self.gym_env.close()
