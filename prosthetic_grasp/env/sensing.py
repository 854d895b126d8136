"""What lies between the world and the observation: the episode's sensor noise and delay, then the stacked history
of frames (`obs_history`). Off, both are the identity (the paper's observation)."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

SENSED_INFO: tuple[str, ...] = ("closure", "distance", "normalized_distance")
"""The info values that are noisy and late alike with the observation (object_height, lifted, is_success stay true)."""


class Sensing:
    """Noise and delay (drawn per episode: `reset`), then `history` frames `history_step` control steps apart."""

    def __init__(self, history: int = 1, history_step: int = 1) -> None:
        self.history, self.history_step = int(history), int(history_step)
        span = (self.history - 1) * self.history_step + 1
        self.frames: deque | None = deque(maxlen=span) if self.history > 1 else None  # the newest last
        self.readings: deque | None = None  # the readings the delay holds back, the oldest first
        self.noise: float | None = None  # (the observation's standard deviation)

    def reset(self, noise: float | None, delay: int | None) -> None:
        """A new episode with these draws (None: off); forgets the last episode's frames."""
        self.noise = noise
        self.readings = deque(maxlen=(delay or 0) + 1) if noise is not None or delay is not None else None
        if self.frames is not None:
            self.frames.clear()

    def __call__(self, vector: np.ndarray, info: dict[str, Any], rng: np.random.Generator) -> np.ndarray:
        """The observation the agent gets for the world's `vector`; `info`'s SENSED_INFO values are made to match."""
        if self.readings is not None:
            vector = self._sense(vector, info, self.readings, rng)
        if self.frames is not None:
            vector = self._stacked(vector, self.frames)
        return vector

    def _sense(self, obs: np.ndarray, info: dict[str, Any], readings: deque, rng: np.random.Generator) -> np.ndarray:
        reading = np.concatenate([obs, [info[k] for k in SENSED_INFO]])
        if self.noise:
            reading = reading + rng.normal(0.0, self.noise, reading.shape)
        if not readings:  # at reset: as if the sensors had read this all along
            readings.extend([reading] * (readings.maxlen or 1))
        readings.append(reading)
        late = readings[0]
        info.update(zip(SENSED_INFO, late[-3:].tolist()))
        return late[:-3].copy()

    def _stacked(self, frame: np.ndarray, frames: deque) -> np.ndarray:
        """`frame` followed by the frames history_step, 2 history_step, ... control steps before it; at reset the
        history is as if the hand had rested there all along (as the delay's)."""
        if not frames:
            frames.extend([frame] * (frames.maxlen or 1))
        else:
            frames.append(frame)
        return np.concatenate([frames[-1 - i * self.history_step] for i in range(self.history)])
