"""Baseline policies the expert is compared with: uniform random actions and always closing."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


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
