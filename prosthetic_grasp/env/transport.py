"""The human's hand transport: Hoff and Arbib's minimum-jerk time-to-arrive controller (paper II-E).

Each axis follows X' = A(D) X + B(D) u with X = [x, x', x''], D = T - t + delta the regularized time
to arrive, and u the target. The system is integrated once per control step with D held at the step's
midpoint (an exact zero-order-hold step, stable for any step size), and the step matrices are cached,
so stepping costs one small matrix product. Needs no MuJoCo.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import Protocol

import numpy as np
from scipy.linalg import expm

DELTA_FRACTION: float = 0.005  # delta = 0.005 T (paper II-E; the code used 0.01 T, which strays 4.4 mm, see docs).


def min_jerk_profile(s: np.ndarray | float) -> np.ndarray | float:
    """Closed-form minimum-jerk displacement fraction 10 s^3 - 15 s^4 + 6 s^5 for s in [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def hoff_arbib_matrices(remaining: float) -> tuple[np.ndarray, np.ndarray]:
    """A and B of the Hoff-Arbib controller for a time to arrive `remaining` = D (s)."""
    d = remaining
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-60.0 / d**3, -36.0 / d**2, -9.0 / d]])
    b = np.array([0.0, 0.0, 60.0 / d**3])
    return a, b


@lru_cache(maxsize=64)
def _segment_step_matrices(duration: float, dt: float, delta: float) -> np.ndarray:
    """Zero-order-hold transition matrices (n_steps, 4, 4) acting on [x, x', x'', u]."""
    n_steps = int(round(duration / dt))
    mats = np.empty((n_steps, 4, 4))
    for k in range(n_steps):
        remaining = duration - (k + 0.5) * dt + delta
        a, b = hoff_arbib_matrices(remaining)
        m = np.zeros((4, 4))
        m[:3, :3] = a
        m[:3, 3] = b
        mats[k] = expm(m * dt)
    mats.setflags(write=False)
    return mats


class Transport(Protocol):
    """What the environment asks of a hand transport: where the palm is, one control step at a time."""

    @property
    def n_steps(self) -> int: ...

    @property
    def position(self) -> np.ndarray: ...

    def step(self) -> np.ndarray: ...


class MinimumJerkTransport:
    """Piecewise rectilinear hand transport through waypoints, one minimum-jerk piece per segment.

    Args:
        waypoints: (n + 1, 3) positions (m): the start, then the goal of each piece.
        durations: n piece durations (s), each a whole number of control steps.
        dt: control step (s).
        delta_fraction: delta as a fraction of each piece's duration.
    """

    def __init__(
        self,
        waypoints: np.ndarray | Sequence[Sequence[float]],
        durations: Sequence[float],
        dt: float,
        delta_fraction: float = DELTA_FRACTION,
    ) -> None:
        self.waypoints = np.asarray(waypoints, dtype=np.float64)
        self.durations = tuple(float(t) for t in durations)
        if self.waypoints.ndim != 2 or self.waypoints.shape[1] != 3:
            raise ValueError(f"waypoints must have shape (n + 1, 3), got {self.waypoints.shape}")
        if not self.durations:
            raise ValueError("need at least one piece: two waypoints and one duration")
        if len(self.durations) != len(self.waypoints) - 1:
            raise ValueError(f"need {len(self.waypoints) - 1} durations, got {len(self.durations)}")
        if dt <= 0 or any(t < dt for t in self.durations):
            raise ValueError(f"durations {self.durations} must each be at least one step dt={dt}")
        if delta_fraction <= 0:
            raise ValueError(f"delta_fraction must be > 0, got {delta_fraction}")
        self.dt = float(dt)
        self._mats = [_segment_step_matrices(t, self.dt, delta_fraction * t) for t in self.durations]
        self.reset()

    @property
    def total_duration(self) -> float:
        """Duration of all pieces together (s)."""
        return float(sum(self.durations))

    @property
    def n_steps(self) -> int:
        """Control steps until the last piece ends."""
        return sum(len(m) for m in self._mats)

    def reset(self) -> np.ndarray:
        """Back to rest at the first waypoint; returns the position."""
        # Rows: x, x', x'', u; columns: the three axes.
        self._state = np.zeros((4, 3))
        self._state[0] = self.waypoints[0]
        self._segment = 0
        self._step_in_segment = 0
        self._set_target()
        return self.position

    def _set_target(self) -> None:
        seg = min(self._segment, len(self.durations) - 1)
        self._state[3] = self.waypoints[seg + 1]

    @property
    def position(self) -> np.ndarray:
        """Current hand position (m), a copy."""
        return self._state[0].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Current hand velocity (m/s), a copy."""
        return self._state[1].copy()

    @property
    def finished(self) -> bool:
        """True once the last piece has ended; the hand then stays at the last waypoint."""
        return self._segment >= len(self._mats)

    def step(self) -> np.ndarray:
        """Advance one control step; returns the new position."""
        if not self.finished:
            self._state = self._mats[self._segment][self._step_in_segment] @ self._state
            self._step_in_segment += 1
            if self._step_in_segment == len(self._mats[self._segment]):
                self._segment += 1
                self._step_in_segment = 0
                self._set_target()
        return self.position

    def closed_form(self, t: float) -> np.ndarray:
        """The ideal minimum-jerk path at time t (s), piece by piece, for comparison."""
        start = 0.0
        for k, duration in enumerate(self.durations):
            if t <= start + duration or k == len(self.durations) - 1:
                s = (t - start) / duration
                a, b = self.waypoints[k], self.waypoints[k + 1]
                return a + (b - a) * min_jerk_profile(s)
            start += duration
        return self.waypoints[-1].copy()


class PathTransport:
    """A hand path computed in advance, one pose per control step (the last one is held).

    Args:
        positions: (n + 1, 3) palm-centre positions (m), the first at reset.
        quats: (n + 1, 4) hand orientations (w, x, y, z).
    """

    def __init__(self, positions: np.ndarray, quats: np.ndarray) -> None:
        self.positions = np.asarray(positions, dtype=np.float64)
        self.quats = np.asarray(quats, dtype=np.float64)
        if self.positions.ndim != 2 or self.positions.shape[1] != 3 or len(self.positions) < 2:
            raise ValueError(f"positions must have shape (n + 1, 3) with n >= 1, got {self.positions.shape}")
        if self.quats.shape != (len(self.positions), 4):
            raise ValueError(f"quats must have shape ({len(self.positions)}, 4), got {self.quats.shape}")
        self.reset()

    @property
    def n_steps(self) -> int:
        """Control steps from the first pose to the last."""
        return len(self.positions) - 1

    @property
    def finished(self) -> bool:
        return self._index >= self.n_steps

    @property
    def position(self) -> np.ndarray:
        """Palm-centre position now (m), a copy."""
        return self.positions[self._index].copy()

    @property
    def quat(self) -> np.ndarray:
        """Hand orientation now (w, x, y, z), a copy."""
        return self.quats[self._index].copy()

    def reset(self) -> np.ndarray:
        """Back to the first pose; returns the position."""
        self._index = 0
        return self.position

    def step(self) -> np.ndarray:
        """Advance one control step (the last pose is held); returns the new position."""
        if self._index < self.n_steps:
            self._index += 1
        return self.positions[self._index]


def rollout_positions(transport: MinimumJerkTransport) -> np.ndarray:
    """Every position of a minimum-jerk transport from its start to its end, (n_steps + 1, 3)."""
    transport.reset()
    path = [transport.position] + [transport.step() for _ in range(transport.n_steps)]
    transport.reset()
    return np.array(path)


def warp_piece(positions: np.ndarray, n_piece: int, exponent: float) -> np.ndarray:
    """Re-time the first `n_piece` steps of a path by s -> s^exponent (same path, other speed profile)."""
    out = positions.copy()
    s = (np.arange(n_piece + 1) / n_piece) ** exponent * n_piece
    for k in range(3):
        out[: n_piece + 1, k] = np.interp(s, np.arange(n_piece + 1), positions[: n_piece + 1, k])
    return out


def tremor_offsets(n: int, dt: float, amplitude: float, frequency: float, phase: float,
                   direction: np.ndarray) -> np.ndarray:  # fmt: skip
    """(n, 3) sinusoidal tremor displacements (m) along a unit `direction`."""
    t = np.arange(n) * dt
    return amplitude * np.sin(2 * np.pi * frequency * t + phase)[:, None] * np.asarray(direction)[None, :]
