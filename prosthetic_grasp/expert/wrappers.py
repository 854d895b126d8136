"""Wrappers that bring the scripted expert into a Gymnasium environment, keeping the environment free of it: its
action in `info`, or the action space of a residual on it."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from prosthetic_grasp.expert.scripted_expert import MemberPerEpisode, ScriptedExpert, make_expert, with_correction


def hand_expert(env: gym.Env) -> ScriptedExpert | MemberPerEpisode:
    """The paper's expert for `env`'s action count, with the values its hand declares (make_expert's "paper")."""
    n_actions = int(np.prod(env.action_space.shape or (1,)))
    return make_expert("paper", n_actions, getattr(env.unwrapped, "hand", None))


class ExpertActionInfo(gym.Wrapper):
    """Puts `info["expert_action"]`, what the scripted expert would do now, into every reset and step."""

    def __init__(self, env: gym.Env, expert: ScriptedExpert | None = None) -> None:
        super().__init__(env)
        self.expert = expert or hand_expert(env)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        info["expert_action"] = self.expert.act(info)
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["expert_action"] = self.expert.act(info)
        return obs, float(reward), terminated, truncated, info


class ResidualOnExpert(gym.Wrapper):
    """The environment as a residual learner sees it (the training option `residual`): the action is a correction
    added to the scripted expert's command, clipped to [-1, 1], so an action of zero is the expert. Any library's
    learner (Stable-Baselines3, CleanRL) learns a residual on the expert through it."""

    def __init__(self, env: gym.Env, expert: ScriptedExpert | None = None) -> None:
        super().__init__(env)
        self.expert = expert or hand_expert(env)
        self._info: dict[str, Any] = {}

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._info = info
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        command = with_correction(self.expert.act(self._info), np.asarray(action, dtype=np.float32))
        obs, reward, terminated, truncated, info = self.env.step(command)
        self._info = info
        return obs, float(reward), terminated, truncated, info
