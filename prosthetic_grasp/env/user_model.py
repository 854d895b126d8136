"""The user in the loop: how the person carrying the prosthesis plays their recorded reach back.

`replay` (the default) is the recording as it was: the lift starts on the recording's schedule, whatever the
hand does. `waits` is a user who watches the hand: the recording plays through the approach and its
overshoot, slows to a stop where its lift would begin, and lifts once the hand holds the object (at least two
digits on it, or the fingers settled on it) and a visual reaction time has passed, or after a maximum wait,
whatever the hand holds. `hurried` is a careless user: from the recording's `reached` on, it plays faster by a
factor, so the lift comes early.

Both change only the playback rate r (recorded control steps per control step), and r changes smoothly (a
smoothstep over `RAMP_TIME`), so the palm's path is the recording's and neither its position nor its velocity
jumps where a hold begins or ends. Needs no MuJoCo.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from prosthetic_grasp.env import scene_constants as sc
from prosthetic_grasp.env.reach_replay import HumanReachTransport, interpolate_quats

USERS: tuple[str, ...] = ("replay", "waits", "hurried")
REACTION_TIME: float = 0.23  # (s) visual simple reaction time: 231 ms, mean of 1,469 adults (Woods et al. 2015)
MAX_WAIT: float = 2.0  # (s) the longest a waiting user holds still before lifting anyway (our choice; see docs)
HURRY: float = 1.5  # (x) how much faster a hurried user plays the recording from `reached` on (our choice)
RAMP_TIME: float = 0.3  # (s) the playback rate changes from one value to the next over this long
LIFT_RISE: float = 0.002  # (m) the lift begins where the palm has risen this far above its height at `reached`
SETTLE_TIME: float = 0.2  # (s) closure that changed less than SETTLE_CLOSURE over this long has settled
SETTLE_CLOSURE: float = 0.005
SETTLE_STEPS: int = round(SETTLE_TIME / sc.CONTROL_TIMESTEP) + 1
"""The closures `sees_grip` compares: SETTLE_TIME of control steps and the one before them."""


def smoothstep(s: float) -> float:
    """0 at s <= 0, 1 at s >= 1, 3 s^2 - 2 s^3 between (zero slope at both ends)."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def lift_onset(replay: HumanReachTransport) -> int:
    """The control step of `replay` at which its lift begins: the last step at or after `reached` before the palm
    has risen LIFT_RISE above its height at `reached` (the end of the recording if it never does)."""
    heights = replay.positions[:, 2]
    reached = min(int(round(replay.reached_time / replay.dt)), replay.n_steps)
    risen = np.flatnonzero(heights[reached:] > heights[reached] + LIFT_RISE)
    return reached + max(int(risen[0]) - 1, 0) if len(risen) else replay.n_steps


class UserReplay:
    """A recorded reach as a `waits` or `hurried` user plays it; a transport (step, position, quat, n_steps).

    Call `see(holds)` before each `step()` with whether the hand holds the object now (what the user sees).
    """

    def __init__(self, replay: HumanReachTransport, user: str, dt: float, reaction_time: float = REACTION_TIME,
                 max_wait: float = MAX_WAIT, hurry: float = HURRY) -> None:  # fmt: skip
        if user not in USERS[1:]:
            raise ValueError(f"unknown user {user!r} for UserReplay; choose one of {', '.join(USERS[1:])}")
        self.replay, self.user, self.dt = replay, user, float(dt)
        self.reaction_time, self.max_wait, self.hurry = float(reaction_time), float(max_wait), float(hurry)
        self.reached = replay.reached_time / self.dt  # (recorded control steps)
        self.hold_at = float(lift_onset(replay))
        self._ramp = RAMP_TIME / self.dt  # (control steps)
        extra = (self.max_wait + 2 * RAMP_TIME) / self.dt if user == "waits" else 0.0
        self.n_steps = replay.n_steps + int(math.ceil(extra))
        """control steps this episode may last: the recording's, and for `waits` the longest hold"""
        self.reset()

    def reset(self) -> np.ndarray:
        self.tau, self.rate, self.time = 0.0, 1.0, 0.0
        self._phase = "play"  # play, slow, held, resume, done (no more holds)
        self._since = 0.0  # when the current phase began (s)
        self._from_rate = 1.0  # the rate a ramp started at
        self._ready_at = math.inf  # when the user will lift: the grip seen, plus the reaction time (s)
        self._waiting_since = math.inf
        self.waited = 0.0
        """how long this user has slowed or held for the grip so far (s)"""
        return self.position

    @property
    def finished(self) -> bool:
        """Whether the recording has played to its end."""
        return self.tau >= self.replay.n_steps

    @property
    def position(self) -> np.ndarray:
        """Palm-centre position now (m)."""
        positions = self.replay.positions
        k = min(int(self.tau), len(positions) - 2)
        w = min(self.tau - k, 1.0)
        return (1.0 - w) * positions[k] + w * positions[k + 1]

    @property
    def quat(self) -> np.ndarray:
        """Hand orientation now (w, x, y, z)."""
        quats = self.replay.quats
        k = min(int(self.tau), len(quats) - 2)
        return interpolate_quats(np.array([k, k + 1.0]), quats[k : k + 2], np.array([min(self.tau, k + 1.0)]))[0]

    def see(self, holds: bool) -> None:
        """What the user sees now: whether the hand holds the object (the first grip starts the reaction time)."""
        if holds and self._ready_at == math.inf:
            self._ready_at = self.time + self.reaction_time

    def step(self) -> np.ndarray:
        """Advance one control step; returns the new palm position."""
        self.time += self.dt
        self.rate = self._next_rate()
        self.tau = min(self.tau + self.rate, float(self.replay.n_steps))
        return self.position

    def _ramp_to(self, target: float) -> float:
        """The rate of a ramp from the rate it started at to `target`, over RAMP_TIME."""
        return self._from_rate + (target - self._from_rate) * smoothstep((self.time - self._since) / RAMP_TIME)

    def _start(self, phase: str) -> None:
        self._phase, self._since, self._from_rate = phase, self.time - self.dt, self.rate

    def _next_rate(self) -> float:
        if self.user == "hurried":
            if self._phase == "play" and self.tau >= self.reached:
                self._start("resume")
            return self._ramp_to(self.hurry) if self._phase == "resume" else 1.0
        ready = self.time >= self._ready_at
        if self._phase == "play" and self.tau + self._ramp / 2 >= self.hold_at:
            if ready:
                self._phase = "done"
            else:
                self._start("slow")
                self._waiting_since = self.time - self.dt
        if self._phase in ("slow", "held"):
            self.waited = self.time - self._waiting_since
            if ready or self.waited >= self.max_wait:
                self._start("resume")
            elif self._phase == "slow":
                rate = self._ramp_to(0.0)
                if rate <= 0.0:
                    self._phase = "held"
                return rate
            else:
                return 0.0
        if self._phase == "resume":
            rate = self._ramp_to(1.0)
            if rate >= 1.0:
                self._phase = "done"
            return rate
        return 1.0


def sees_grip(bodies: list[int], finger_of_body: dict[int, int], recent_closures: deque, closing: bool) -> bool:
    """What a watching user takes for a grip: at least two digits on the object (`bodies`: the hand's bodies that
    touch it; `finger_of_body` names their digits), or the hand on it, told to close (`closing`), with its closure
    settled (changed less than SETTLE_CLOSURE over the last SETTLE_TIME: `recent_closures`, full): the object stops
    the fingers."""
    digits = {finger_of_body[body] for body in bodies if body in finger_of_body}
    closures = recent_closures
    settled = len(closures) == closures.maxlen and max(closures) - min(closures) < SETTLE_CLOSURE
    return len(digits) >= 2 or (bool(bodies) and closing and settled)
