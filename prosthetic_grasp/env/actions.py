"""The finger command an environment accepts: one value in [-1, 1] per action dimension."""

from __future__ import annotations

import math

import numpy as np


def checked_action(action: np.ndarray, n: int, mode: str) -> np.ndarray:
    """`action` as a float64 vector of `n` values within [-1, 1]: finite values outside are clipped, a scalar is
    taken for one value; NaN, infinite or wrongly shaped actions raise ValueError (`mode`: the action mode named)."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (n,):
        if n == 1 and a.shape == ():
            a = a.reshape(1)
        else:
            raise ValueError(f"action must have shape ({n},) for action_mode={mode!r}, got {a.shape}")
    values = a.tolist()  # (a few Python floats are quicker to check than a small array)
    if not math.isfinite(sum(values)):  # NaN or inf anywhere makes the sum non-finite
        raise ValueError(f"action must be finite, got {values}")
    if min(values) >= -1.0 and max(values) <= 1.0:
        return a
    return np.minimum(np.maximum(a, -1.0), 1.0)
