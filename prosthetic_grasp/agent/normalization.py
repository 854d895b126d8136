"""Running observation normalization, as in the authors' implementation (SPEC 6)."""

from __future__ import annotations

import numpy as np


class RunningMeanStd:
    """Mean and variance of a stream of vectors (parallel-update formula of Chan et al.)."""

    def __init__(self, shape: tuple[int, ...] = (), epsilon: float = 1e-4) -> None:
        self.mean = np.zeros(shape, dtype=np.float64)
        self.var = np.ones(shape, dtype=np.float64)
        self.count = epsilon

    def update(self, x: np.ndarray) -> None:
        """Add a batch (first axis) or one sample."""
        x = np.asarray(x, dtype=np.float64).reshape((-1, *self.mean.shape))
        batch_mean, batch_var, n = x.mean(axis=0), x.var(axis=0), x.shape[0]
        delta = batch_mean - self.mean
        total = self.count + n
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + batch_var * n + delta**2 * self.count * n / total) / total
        self.count = total

    def state_dict(self) -> dict:
        return {"mean": self.mean.copy(), "var": self.var.copy(), "count": self.count}

    def load_state_dict(self, state: dict) -> None:
        self.mean, self.var, self.count = np.array(state["mean"]), np.array(state["var"]), float(state["count"])


def normalize(obs: np.ndarray, mean: np.ndarray, inv_std: np.ndarray, clip: float) -> np.ndarray:
    """(obs - mean) * inv_std clipped to +-clip, as float32: the one definition training, a trained policy and
    its exports use (export.py and runtime.py compute the same in their own graph; tests hold them to this)."""
    return np.clip((obs - mean) * inv_std, -clip, clip).astype(np.float32)


class ObservationNormalizer:
    """(obs - mean) / std clipped to +-clip; statistics grow with every collected observation."""

    def __init__(self, n_obs: int, clip: float = 5.0, enabled: bool = True) -> None:
        self.rms = RunningMeanStd((n_obs,))
        self.clip = clip
        self.enabled = enabled

    def update(self, obs: np.ndarray) -> None:
        if self.enabled:
            self.rms.update(obs)

    def scale(self) -> tuple[np.ndarray, np.ndarray]:
        """(mean, 1 / std) as float32, for normalizing inside a network or an exported controller."""
        if not self.enabled:
            n = self.rms.mean.shape[0]
            return np.zeros(n, np.float32), np.ones(n, np.float32)
        return self.rms.mean.astype(np.float32), (1.0 / np.sqrt(self.rms.var + 1e-8)).astype(np.float32)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if not self.enabled:
            return obs.astype(np.float32, copy=False)
        mean, inv_std = self.scale()
        return normalize(obs, mean, inv_std, self.clip)

    def state_dict(self) -> dict:
        return {"rms": self.rms.state_dict(), "clip": self.clip, "enabled": self.enabled}

    def load_state_dict(self, state: dict) -> None:
        self.rms.load_state_dict(state["rms"])
        self.clip, self.enabled = state["clip"], state["enabled"]
