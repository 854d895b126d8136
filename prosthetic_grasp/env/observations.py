"""Observation elements (paper Table I) and the observation sets O0-O5 (paper Table III, SPEC 1)."""

from __future__ import annotations

ELEMENT_SIZES: dict[str, int] = {
    "position": 25,  # hand joint positions 11, hand pose 7 (position, quaternion), object pose 7
    "velocity": 23,  # hand joint velocities 11, hand velocity 6, object velocity 6
    "r_rel": 3,  # object position minus palm centre (m)
    "abs_r_rel": 1,  # |r_rel| (m)
    "abs_r_rel_xy": 1,  # |r_rel| projected on the table (m)
    "closure": 1,  # h: 0 fully open, 1 fully closed
    "normalized_distance": 1,  # d = |r_rel,xy| / |r_rel,xy| at reset (the expert's input)
}
"""Size of each observation element."""

ELEMENT_BOUNDS: dict[str, tuple[float, float]] = {
    "position": (-10.0, 10.0),  # m, rad and quaternion components: far beyond anything reachable
    "velocity": (-1000.0, 1000.0),  # m/s and rad/s
    "r_rel": (-10.0, 10.0),
    "abs_r_rel": (0.0, 10.0),
    "abs_r_rel_xy": (0.0, 10.0),
    "closure": (-0.5, 1.5),  # soft joint limits let h leave [0, 1] by a little
    "normalized_distance": (0.0, 100.0),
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


def obs_set_size(name: str) -> int:
    """Length of the observation vector of set `name` (one of OBS_SETS)."""
    return sum(ELEMENT_SIZES[e] for e in OBS_SETS[name])
