"""Observation elements (paper Table I), the observation sets O0-O5 (paper Table III, SPEC 1) and O6, the palm
camera with what the hand itself senses (no object pose, no distance: what a prosthesis can measure)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

PAPER_HAND_JOINTS: int = 11
"""The paper's hands (ours and the authors') have 11 hinges; another hand's sets grow or shrink with its joints."""


def element_sizes(n_joints: int = PAPER_HAND_JOINTS, n_touch: int = 0) -> dict[str, int]:
    """Size of each observation element for a hand of `n_joints` joints and `n_touch` touch sites."""
    return {
        "position": n_joints + 14,  # hand joint positions, hand pose 7 (position, quaternion), object pose 7
        "velocity": n_joints + 12,  # hand joint velocities, hand velocity 6, object velocity 6
        "r_rel": 3,  # object position minus palm centre (m)
        "abs_r_rel": 1,  # |r_rel| (m)
        "abs_r_rel_xy": 1,  # |r_rel| projected on the table (m)
        "closure": 1,  # h: 0 fully open, 1 fully closed
        "normalized_distance": 1,  # d = |r_rel,xy| / |r_rel,xy| at reset (the expert's input)
        "object_size": 2,  # the object's extent from its centre towards the hand and its height (m)
        "touch": n_touch,  # each touch site's pressure sensor reading (N), in the hand's touch_sites order
    }


ELEMENT_SIZES: dict[str, int] = element_sizes()
"""Size of each observation element with the paper's 11-joint hand (O0 52: position 25, velocity 23, ...)."""

ELEMENT_BOUNDS: dict[str, tuple[float, float]] = {
    "position": (-10.0, 10.0),  # m, rad and quaternion components: far beyond anything reachable
    "velocity": (-1000.0, 1000.0),  # m/s and rad/s
    "r_rel": (-10.0, 10.0),
    "abs_r_rel": (0.0, 10.0),
    "abs_r_rel_xy": (0.0, 10.0),
    "closure": (-0.5, 1.5),  # soft joint limits let h leave [0, 1] by a little
    "normalized_distance": (0.0, 100.0),
    "object_size": (0.0, 1.0),
    "touch": (0.0, 20.0),  # N: twice the sensor's saturation (env/touch.py)
}
"""Finite bounds of each element for the observation space (a physics state outside them has diverged)."""

OBS_SETS: dict[str, tuple[str, ...]] = {
    "O0": ("position", "velocity", "r_rel", "abs_r_rel"),
    "O1": ("position", "velocity", "abs_r_rel_xy"),
    "O2": ("position", "closure"),
    "O3": ("r_rel", "closure"),
    "O4": ("r_rel", "abs_r_rel", "closure"),
    "O5": ("closure", "normalized_distance"),
}
"""The elements of each observation set, in the order they are concatenated."""


@dataclass(frozen=True)
class StepReading:
    """What one step's state observation is assembled from, read once by the environment."""

    position: np.ndarray  # the hand's joints, then the hand's and the object's poses
    velocity: np.ndarray  # the hand's joint velocities, then the hand's and the object's velocities
    r_rel: np.ndarray  # object position minus palm centre (m)
    distance: float  # |r_rel| in the table plane (m)
    initial_distance: float  # that distance at reset (m)
    closure: float
    object_size: tuple[float, float]  # towards the hand, height (m)
    touch: np.ndarray  # N, one per touch site


READERS: dict[str, Callable[[StepReading], np.ndarray | tuple[float, ...] | float]] = {
    "position": lambda s: s.position,
    "velocity": lambda s: s.velocity,
    "r_rel": lambda s: s.r_rel,
    "abs_r_rel": lambda s: math.hypot(s.distance, float(s.r_rel[2])),
    "abs_r_rel_xy": lambda s: s.distance,
    "closure": lambda s: s.closure,
    "normalized_distance": lambda s: s.distance / s.initial_distance,
    "object_size": lambda s: s.object_size,
    "touch": lambda s: s.touch,
}
"""How each element's value is computed from a step's reading (the sizes are `element_sizes`)."""


def state_vector(layout: list[tuple[str, int, int]], reading: StepReading) -> np.ndarray:
    """The state observation of `layout` (`obs_set_layout`) from one step's `reading`."""
    obs = np.empty(layout[-1][2])
    for element, start, stop in layout:
        obs[start:stop] = READERS[element](reading)
    return obs


EXTRA_ELEMENTS: tuple[str, ...] = ("object_size", "touch")
"""Elements beyond the paper's sets that `obs_extra` may append to a state set (after the set's own)."""


def obs_set_layout(name: str, n_joints: int = PAPER_HAND_JOINTS, extra: tuple[str, ...] = (), n_touch: int = 0
                   ) -> list[tuple[str, int, int]]:  # fmt: skip
    """(element, start, stop) of each element of state set `name`, then of the `extra` elements, in its
    vector, for a hand of `n_joints` joints and `n_touch` touch sites."""
    sizes, layout, start = element_sizes(n_joints, n_touch), [], 0
    for element in (*OBS_SETS[name], *extra):
        layout.append((element, start, start + sizes[element]))
        start += sizes[element]
    return layout


def obs_set_size(name: str, n_joints: int = PAPER_HAND_JOINTS, extra: tuple[str, ...] = (), n_touch: int = 0) -> int:
    """Length of the observation vector of set `name` (one of OBS_SETS) with the `extra` elements, for a hand
    of `n_joints` joints and `n_touch` touch sites (one frame: obs_history multiplies it)."""
    sizes = element_sizes(n_joints, n_touch)
    return sum(sizes[e] for e in (*OBS_SETS[name], *extra))


SENSED_SIZES: dict[str, int] = {
    "joint_position": PAPER_HAND_JOINTS,  # hand joint angles (rad), in the order of the hand's `joints`
    "joint_velocity": PAPER_HAND_JOINTS,  # their velocities (rad/s)
    "hand_velocity": 3,  # the hand's linear velocity in its own frame (m/s), as an IMU integrates it
    "hand_angular_velocity": 3,  # the hand's angular velocity in its own frame (rad/s), a gyroscope's reading
    "gravity": 3,  # the downward unit vector in the hand's frame, as an accelerometer senses it at rest
    "closure": 1,  # h, from the joint angles alone
}
"""The hand's own measurements in O6's `sensed` vector, in this order; then, for a hand that declares touch
sites, one pressure reading (N) per site."""

SENSED_SIZE: int = sum(SENSED_SIZES.values())


def sensed_size(n_joints: int = PAPER_HAND_JOINTS, n_touch: int = 0) -> int:
    """Length of O6's `sensed` vector for a hand of `n_joints` joints and `n_touch` touch sites (32 + 6 = 38 for
    the paper's hands: 32 before touch)."""
    return SENSED_SIZE + 2 * (n_joints - PAPER_HAND_JOINTS) + n_touch


SENSED_BOUND: float = 1000.0
"""Finite bound of every `sensed` element (rad/s and m/s; a state outside it has diverged)."""

PIXEL_OBS_SETS: tuple[str, ...] = ("O6",)
"""Observation sets with a camera image: a Gymnasium Dict {"image": uint8 (H, W, C), "sensed": float64}."""

IMAGE_CHANNELS: dict[str, int] = {"rgb": 3, "depth": 1, "rgbd": 4}
"""What O6's image holds (`image_channels`) and its channel count; depth is 0-255 over DEPTH_RANGE."""

DEPTH_RANGE: float = 0.5  # (m) depth maps [0, 0.5] m to [0, 255]; farther reads 255.

OBS_SET_NAMES: tuple[str, ...] = (*OBS_SETS, *PIXEL_OBS_SETS)
"""Every observation set an environment accepts."""


def state_space(elements: tuple[str, ...], sizes: dict[str, int], frames: int = 1) -> spaces.Box:
    """The Box of a state observation: `elements` of `sizes` within ELEMENT_BOUNDS, `frames` times over."""
    low = np.concatenate([np.full(sizes[e], ELEMENT_BOUNDS[e][0]) for e in elements])
    high = np.concatenate([np.full(sizes[e], ELEMENT_BOUNDS[e][1]) for e in elements])
    return spaces.Box(np.tile(low, frames), np.tile(high, frames), dtype=np.float64)


def pixel_space(image_shape: tuple[int, ...], n_sensed: int) -> spaces.Dict:
    """O6's Dict: the palm camera's uint8 "image" of `image_shape` and the hand's own "sensed" readings."""
    return spaces.Dict({
        "image": spaces.Box(0, 255, image_shape, dtype=np.uint8),
        "sensed": spaces.Box(-SENSED_BOUND, SENSED_BOUND, (n_sensed,), dtype=np.float64),
    })  # fmt: skip
