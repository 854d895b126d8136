"""Baseline policies the expert is compared with: uniform random actions and always closing."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from prosthetic_grasp.env.hands import HandSpec


class RandomPolicy:
    """Uniform random commands in [-1, 1] from its own seeded generator."""

    def __init__(self, n_actions: int = 1, seed: int | None = None) -> None:
        self.n_actions = n_actions
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, self.n_actions).astype(np.float32)


class AlwaysClosePolicy:
    """Full closing command at every step."""

    def __init__(self, n_actions: int = 1) -> None:
        self.n_actions = n_actions

    def __call__(self, obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
        return np.ones(self.n_actions, dtype=np.float32)


def scripted_policy(name: str, n_actions: int, seed: int = 0,
                    hand: HandSpec | None = None) -> Callable[[np.ndarray, Mapping[str, Any]], np.ndarray]:  # fmt: skip
    """A scripted policy by name (`SCRIPTED_POLICIES`): expert (the paper's), reach-expert (the expert preset
    chosen on recorded reaches), open-expert (the paper's, fingers fully open on the approach: the authors'
    hand), object-expert (per item of --objects, the family member best on it), oracle-expert (per shipped
    recording, a family member that grasped it), random (seeded) or close. The expert on a `hand` that declares
    its own (`[expert]` in hand.toml) takes the hand's values."""
    from prosthetic_grasp.expert.scripted_expert import make_expert

    if name not in SCRIPTED_POLICIES:
        raise ValueError(f"unknown policy {name!r}; choose one of {', '.join(SCRIPTED_POLICIES)}")
    if name == "expert":
        return make_expert("paper", n_actions, hand)
    if name.endswith("-expert"):  # reach-expert, open-expert, object-expert: the training option expert's names
        return make_expert(name.removesuffix("-expert"), n_actions, hand)
    return RandomPolicy(n_actions=n_actions, seed=seed) if name == "random" else AlwaysClosePolicy(n_actions=n_actions)


SCRIPTED_POLICIES: tuple[str, ...] = (
    "expert", "reach-expert", "open-expert", "object-expert", "oracle-expert", "random", "close",
)  # fmt: skip
"""The names `scripted_policy` (and `prosthetic-grasp rollout --policy`) accept."""
