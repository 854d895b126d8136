"""Preallocated replay buffers and the beta-mixed minibatch of Algorithm 1."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import NamedTuple

import numpy as np


class Batch(NamedTuple):
    """A minibatch of transitions (NumPy, float32)."""

    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray  # 1 where the episode ended by termination (no bootstrap), 0 on truncation
    expert: np.ndarray | None = None  # True where the sample came from the expert buffer D'


FIELDS: tuple[str, ...] = ("obs", "action", "reward", "next_obs", "terminated")
"""The arrays of a transition, as `ReplayBuffer` attributes and in checkpoint segments."""


class ReplayBuffer:
    """A ring buffer of (s, a, r, s', terminated) with every array preallocated at `capacity`."""

    def __init__(self, capacity: int, n_obs: int, n_act: int) -> None:
        if capacity <= 0:
            raise ValueError(f"buffer capacity must be > 0, got {capacity}")
        self.capacity = int(capacity)
        self.obs = np.zeros((capacity, n_obs), dtype=np.float32)
        self.next_obs = np.zeros((capacity, n_obs), dtype=np.float32)
        self.action = np.zeros((capacity, n_act), dtype=np.float32)
        self.reward = np.zeros(capacity, dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.float32)
        self.size = 0
        self.position = 0
        self.added = 0  # transitions ever added: number k sits in slot k % capacity while it is held

    def __len__(self) -> int:
        return self.size

    def add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray, terminated: bool) -> None:
        """Store one transition, overwriting the oldest once full."""
        i = self.position
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.terminated[i] = terminated
        self.position = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        self.added += 1

    def sample_indices(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """`n` indices drawn uniformly with replacement."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty buffer")
        return rng.integers(0, self.size, size=n)

    def gather(self, idx: np.ndarray) -> Batch:
        """The transitions at `idx`."""
        return Batch(self.obs[idx], self.action[idx], self.reward[idx], self.next_obs[idx], self.terminated[idx])

    def transitions(self, start: int, end: int) -> dict[str, np.ndarray]:
        """Copies of transitions number `start` .. `end` - 1 in the order they were added (all still held)."""
        if not self.added - self.size <= start <= end <= self.added:
            raise ValueError(f"transitions {start}..{end} are not all held (held: {self.added - self.size}.."
                             f"{self.added})")  # fmt: skip
        slots = np.arange(start, end) % self.capacity
        return {name: getattr(self, name)[slots] for name in FIELDS}

    def restore(self, added: int, segments: Iterable[tuple[int, Mapping[str, np.ndarray]]]) -> None:
        """The buffer as it was after `added` transitions, from (start, arrays) segments (`transitions`) that
        cover every transition it then held; ValueError when they do not."""
        self.added, self.size, self.position = added, min(added, self.capacity), added % self.capacity
        first, filled = added - self.size, 0
        for start, arrays in segments:
            end = start + len(arrays["reward"])
            low, high = max(start, first), min(end, added)
            if low >= high:
                continue
            slots = np.arange(low, high) % self.capacity
            for name in FIELDS:
                getattr(self, name)[slots] = arrays[name][low - start : high - start]
            filled += high - low
        if filled != self.size:
            raise ValueError(f"segments hold {filled} of the {self.size} transitions the buffer held")

    def load_state_dict(self, state: dict) -> None:
        """Restore a buffer saved whole (checkpoints of prosthetic-grasp 0.3 and before)."""
        if state["capacity"] != self.capacity:
            raise ValueError(f"buffer capacity {state['capacity']} in the checkpoint, {self.capacity} here")
        n = state["size"]
        for key in FIELDS:
            getattr(self, key)[:n] = state[key]
        self.size, self.position = n, state["position"]
        self.added = n if n < self.capacity else self.capacity + self.position


def expert_count(beta: float, batch_size: int) -> int:
    """floor(beta M): how many samples of a minibatch come from the expert buffer D' (Algorithm 1)."""
    return math.floor(beta * batch_size + 1e-9)


def sample_mixed(
    rollout: ReplayBuffer, expert: ReplayBuffer, beta: float, batch_size: int, rng: np.random.Generator
) -> Batch:
    """floor(beta M) transitions from the expert buffer D' and the rest from the rollout buffer D."""
    n_expert = expert_count(beta, batch_size)
    parts = []
    if batch_size - n_expert > 0:
        parts.append(rollout.gather(rollout.sample_indices(batch_size - n_expert, rng))[:5])
    if n_expert > 0:
        parts.append(expert.gather(expert.sample_indices(n_expert, rng))[:5])
    fields = parts[0] if len(parts) == 1 else [np.concatenate(f) for f in zip(*parts)]
    obs, action, reward, next_obs, done = fields
    return Batch(obs, action, reward, next_obs, done, expert=np.arange(batch_size) >= batch_size - n_expert)
