"""Carry the hand along a recorded human reach: stretch it in time, align it to the object, replay it.

A recording is in its own frame and clock and a wrist marker's orientation, so it is mapped into the
scene as follows (docs/differences.md says why):

1. Time: stretched by `time_stretch` (the authors used about 2.5x) so the prosthetic fingers, slower than a
   human's, can keep up; sampled at the control rate (positions linearly, orientations by normalized
   linear interpolation between neighbouring samples, which are < 1 degree apart); then held still for
   `HOLD_TIME` after the last sample.
2. Position: shifted so that the palm centre passes through the grasp point at the recording's
   `reached` time, and turned about the vertical so that the recording's final approach (its horizontal
   displacement over the last `APPROACH_WINDOW` of recorded time before `reached`) points along the
   hand's palm normal, the direction the scene's hand grasps in. Heights below `MIN_PALM_HEIGHT` are
   raised to it (recorded starts can lie at table height).
3. Orientation: the hand takes its nominal grasp pose at `reached` and turns, before and after, by the
   recording's own rotation relative to its pose at `reached` (in the turned frame). The marker's
   mounting on the wrist is unknown, so its absolute orientation is not used.

Needs no MuJoCo.
"""

from __future__ import annotations

import math

import numpy as np

from prosthetic_grasp.env.human_reaches import HumanReach
from prosthetic_grasp.env.transport import PathTransport

DEFAULT_TIME_STRETCH: float = 2.5  # recorded time x 2.5 (the authors' follow-up study).
HOLD_TIME: float = 0.4  # (s) the hand stays at the last recorded pose this long (the authors: 20 steps).
APPROACH_WINDOW: float = 0.25  # (s, recorded) the final approach whose direction is aligned with the palm normal.
MIN_PALM_HEIGHT: float = 0.06  # (m) the palm centre is never carried lower (palm half height 0.045 m).
GRASP_SETBACK: float = 0.01  # (m) the palm passes `reached` this far behind the grasp point (see below).


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (w, x, y, z), broadcasting over leading axes."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Inverse of unit quaternions (w, x, y, z)."""
    return np.asarray(q, dtype=np.float64) * np.array([1.0, -1.0, -1.0, -1.0])


def yaw_quat(yaw: float) -> np.ndarray:
    """Rotation by `yaw` (rad) about +z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def interpolate_quats(t: np.ndarray, q: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Orientations at times `at` by normalized linear interpolation (times outside are clamped)."""
    q = np.array(q, dtype=np.float64)
    # Same hemisphere as the previous sample, so neighbours interpolate the short way.
    flips = np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=1) < 0, -1.0, 1.0))
    q[1:] *= flips[:, None]
    at = np.clip(at, t[0], t[-1])
    hi = np.clip(np.searchsorted(t, at, side="right"), 1, len(t) - 1)
    lo = hi - 1
    w = ((at - t[lo]) / (t[hi] - t[lo]))[:, None]
    out = (1.0 - w) * q[lo] + w * q[hi]
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def interpolate_positions(t: np.ndarray, x: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Positions at times `at`, linearly (times outside are clamped)."""
    return np.stack([np.interp(at, t, x[:, k]) for k in range(x.shape[1])], axis=1)


class HumanReachTransport(PathTransport):
    """A recorded reach mapped into the scene and sampled once per control step.

    Args:
        reach: the recording.
        grasp_point: where the palm centre is at the recording's `reached` time (m, scene frame).
        heading: direction of the palm normal at `reached` (rad about +z); the final approach is along it.
        dt: control step (s).
        time_stretch: factor on recorded time (> 0).
    """

    def __init__(
        self,
        reach: HumanReach,
        grasp_point: np.ndarray,
        heading: float,
        dt: float,
        time_stretch: float = DEFAULT_TIME_STRETCH,
    ) -> None:
        if not (math.isfinite(time_stretch) and time_stretch > 0):
            raise ValueError(f"time_stretch={time_stretch!r} must be a finite number > 0")
        self.reach = reach
        self.dt = float(dt)
        self.time_stretch = float(time_stretch)
        t = (reach.t - reach.t[0]) * time_stretch
        t_reached = (reach.phases["reached"] - reach.t[0]) * time_stretch
        n_moving = int(math.floor(t[-1] / dt + 1e-9)) + 1
        n_hold = int(round(HOLD_TIME / dt))
        # The control-step grid, then `reached` and the start of the final approach, in one interpolation.
        at = np.concatenate([np.arange(n_moving) * dt, [t_reached, t_reached - APPROACH_WINDOW * time_stretch]])
        positions = interpolate_positions(t, reach.x, at)
        quats = interpolate_quats(t, reach.q, at[:-1])
        positions, (x_reached, before) = positions[:n_moving], positions[n_moving:]
        quats, q_reached = quats[:n_moving], quats[n_moving]
        approach = x_reached[:2] - before[:2]
        if np.hypot(*approach) < 0.01:  # almost still at the end: use the whole approach
            approach = x_reached[:2] - reach.x[0, :2]
        turn = heading - math.atan2(approach[1], approach[0])
        c, s = math.cos(turn), math.sin(turn)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.grasp_point = np.asarray(grasp_point, dtype=np.float64) - GRASP_SETBACK * np.array(
            [math.cos(heading), math.sin(heading), 0.0]
        )
        """where the palm centre is at the recording's `reached` time (m)"""
        positions = (positions - x_reached) @ rot.T + self.grasp_point
        positions[:, 2] = np.maximum(positions[:, 2], MIN_PALM_HEIGHT)

        # Relative rotation since `reached`, expressed in the turned frame, applied to the grasp pose.
        q_turn = yaw_quat(turn)
        relative = quat_multiply(quats, quat_conjugate(q_reached))
        relative = quat_multiply(quat_multiply(q_turn, relative), quat_conjugate(q_turn))
        quats = quat_multiply(relative, yaw_quat(heading))

        self.reached_time = float(t_reached)
        """time of the recording's `reached` phase after stretching (s from the start)"""
        super().__init__(
            np.concatenate([positions, np.repeat(positions[-1:], n_hold, axis=0)]),
            np.concatenate([quats, np.repeat(quats[-1:], n_hold, axis=0)]),
        )
