"""`success="hold"`: after the lift, the person walks off with the object, and the grasp must survive it.

Once the transport has lifted the object (the minimum-jerk lift has ended, or the recording has played out), the
wrist bounces vertically as a walking person's trunk does, for HOLD_CYCLES steps of gait, and the episode ends.
Success is then the usual one (the object still lifted) at the end of the bounce. The bounce is
z(t) = HOLD_AMPLITUDE (1 - cos(2 pi HOLD_FREQUENCY t)): it starts and ends at rest, with no jump in position or
velocity, and peaks HOLD_AMPLITUDE * (2 pi HOLD_FREQUENCY)^2 = 1.8 m/s^2 above or below gravity.

Sources (docs/differences.md, "A grasp that holds"):
- amplitude: the body's centre of mass rises 3.1 cm in the first half of a walking step's stance (Lee and Farley
  1998, "Determinants of the center of mass trajectory in human walking and running", J. Exp. Biol. 201:2935,
  walking near the walk-run transition speed); an object carried in the hand rides on the trunk, so its vertical
  excursion is taken as those 3.1 cm, peak to peak (an arm that damps the bounce carries less);
- frequency: 1.7 steps a second, the mean instantaneous walking frequency of 49 older adults' sustained walking
  in free living (Urbanek et al. 2018, Physiol. Meas., PMC5875188).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

SUCCESS_DEFINITIONS: tuple[str, ...] = ("lift", "hold")
HOLD_AMPLITUDE = 0.031 / 2  # m: half the trunk's 3.1 cm vertical excursion in a walking step (peak to peak 3.1 cm)
HOLD_FREQUENCY = 1.7  # Hz: steps a second of free-living walking
HOLD_CYCLES = 4  # steps of gait: 118 control steps, 2.36 s (bounce)


def hold_steps(dt: float) -> int:
    """Control steps of the bounce (`dt`: the control step, s)."""
    return int(round(HOLD_CYCLES / HOLD_FREQUENCY / dt))


def bounce(k: int, dt: float) -> float:
    """The wrist's height above the lifted pose `k` control steps into the bounce (m): HOLD_CYCLES whole cycles
    in hold_steps(dt) steps (1.695 Hz at 50 Hz control, so that it ends at rest)."""
    return HOLD_AMPLITUDE * (1.0 - math.cos(2.0 * math.pi * HOLD_CYCLES * min(k, hold_steps(dt)) / hold_steps(dt)))


class HoldTest:
    """A transport followed by the walking bounce (a transport: step, position, n_steps, and quat, finished and
    see where the wrapped one has them).

    Args:
        inner: the episode's transport (minimum jerk, a path, a recording, or a user playing one).
        lifted_after: control steps after which the inner transport has lifted (the episode's length without the
            bounce).
        dt: the control step (s).
        user: the inner transport is a user who ends the episode when `finished` (a user who waits: the recording
            played out), which may come before `lifted_after`.
    """

    def __init__(self, inner: Any, lifted_after: int, dt: float, user: bool = False) -> None:
        self.inner, self.lifted_after, self.dt, self.user = inner, lifted_after, dt, user
        self.extra = hold_steps(dt)
        self.n_steps = lifted_after + self.extra
        self._i = 0  # control steps so far
        self._start: int | None = None  # the step the bounce started at

    def _inner_done(self) -> bool:
        return self._i >= self.lifted_after or (self.user and bool(self.inner.finished))

    @property
    def finished(self) -> bool:
        """The bounce is over."""
        return self._start is not None and self._i - self._start >= self.extra

    @property
    def offset(self) -> np.ndarray:
        """The bounce's displacement now (m)."""
        return np.array([0.0, 0.0, 0.0 if self._start is None else bounce(self._i - self._start, self.dt)])

    @property
    def position(self) -> np.ndarray:
        return self.inner.position + self.offset

    @property
    def quat(self) -> np.ndarray:
        return self.inner.quat

    def see(self, holds: bool) -> None:
        """A watching user's view of the grip, for a user who waits (nothing to see in the bounce)."""
        if self._start is None and hasattr(self.inner, "see"):
            self.inner.see(holds)

    def step(self) -> np.ndarray:
        """One control step: the inner transport's, then the bounce on its last pose."""
        if self._start is None:
            self.inner.step()
            self._i += 1
            if self._inner_done():
                self._start = self._i
        else:
            self._i += 1
        return self.position
