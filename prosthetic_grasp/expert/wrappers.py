"""A wrapper that adds the scripted expert's action to `info`, keeping the environment free of the expert."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from prosthetic_grasp.expert.scripted_expert import ScriptedExpert, make_expert


class ExpertActionInfo(gym.Wrapper):
    """Puts `info["expert_action"]`, what the scripted expert would do now, into every reset and step."""

    def __init__(self, env: gym.Env, expert: ScriptedExpert | None = None) -> None:
        super().__init__(env)
        n_actions = int(np.prod(env.action_space.shape or (1,)))
        self.expert = expert or make_expert("paper", n_actions, getattr(env.unwrapped, "hand", None))

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        info["expert_action"] = self.expert.act(info)
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["expert_action"] = self.expert.act(info)
        return obs, float(reward), terminated, truncated, info
