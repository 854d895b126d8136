"""Domain randomization: what a reset may vary beyond the paper's fixed world, all off by default.

`DomainRandomization` lists the options; each is None (off: the paper's value) or a (low, high) range
drawn uniformly at every reset (`object_shapes`: a tuple of shapes drawn uniformly). Each option draws
from its own random stream, seeded by `reset(seed=...)`, so turning one on changes only what it names.
env/model_draws.py writes a sample into a MuJoCo model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import mujoco
import numpy as np

from prosthetic_grasp.env import scene_constants as sc

SHAPES: tuple[str, ...] = ("cylinder", "box", "sphere", "capsule")
"""Objects a cylindrical (power) grasp can hold; all stand upright on the table."""

DEFAULT_OBJECT: dict[str, Any] = {
    "shape": "cylinder",
    "radius": sc.OBJECT_RADIUS,  # (m) cylinder/capsule/sphere radius, box half width
    "height": 2 * sc.OBJECT_HALF_HEIGHT,  # (m) full height (a sphere's is its diameter)
}

# Limits that keep the world physical and graspable by this hand (checked when options are made).
LIMITS: dict[str, tuple[float, float]] = {
    "object_radius": (0.01, 0.045),  # m
    "object_height": (0.06, 0.40),  # m
    "object_mass": (0.01, 3.0),  # kg
    "object_friction": (0.05, 3.0),
    "transport_duration": (3.0, 12.0),  # s
    "speed_profile": (0.5, 2.0),  # exponent of the approach's time warp
    "lateral_offset": (-0.15, 0.15),  # m
    "tremor_amplitude": (0.0, 0.02),  # m
    "obs_noise": (0.0, 1.0),  # std, in each element's units
    "obs_delay": (0, 10),  # control steps
    "actuator_strength": (0.1, 3.0),  # factor
    "light_intensity": (0.2, 2.0),  # factor on the scene lights' diffuse colour
    "object_color": (0.0, 1.0),  # each of red, green, blue
    "table_color": (0.0, 1.0),  # factor on each channel of the table's checker texture
    "image_noise": (0.0, 0.2),  # std, as a fraction of the pixel range
    "camera_shift": (0.0, 0.01),  # m
    "camera_tilt": (0.0, 0.2),  # rad
    "table_pattern": (1.0, 32.0),  # repeats of the checker texture across the table
}

TREMOR_FREQUENCY: tuple[float, float] = (8.0, 12.0)  # (Hz) physiological tremor band.
SPHERE_RADIUS: float = 0.04  # (m) a sphere's radius unless object_radius is randomized (an orange).


PRESETS: dict[str, dict[str, Any]] = {
    "moderate": {
        "object_radius": (0.02, 0.03),
        "object_height": (0.18, 0.32),
        "object_mass": (0.25, 1.0),
        "object_friction": (0.6, 1.0),
        "object_shapes": ("cylinder", "capsule", "box"),
        "transport_duration": (5.0, 7.0),
        "speed_profile": (0.8, 1.25),
        "lateral_offset": (-0.02, 0.02),
        "tremor_amplitude": (0.0, 0.003),
        "obs_noise": (0.0, 0.005),
        "obs_delay": (0, 1),
        "actuator_strength": (0.7, 1.3),
    },
    "camera": {
        "light_intensity": (0.6, 1.4),
        "object_color": (0.1, 0.9),
        "table_color": (0.6, 1.0),
        "image_noise": (0.0, 0.02),
        "camera_shift": (0.0, 0.003),
        "camera_tilt": (0.0, 0.05),
    },
}
"""Named randomizations (`--randomization moderate`). `moderate` is not the robustness grid's level 1
(experiments/studies/robustness.py, GRID) but a training distribution around it: the object ranges and the
reach's duration, speed and offset are level 1's; tremor, observation noise and delay reach from the paper's
none up to level 1's (0-3 mm, sd 0-0.005, 0-1 step, where level 1 fixes 1-3 mm, 0.005 and 1 step); the
actuator strength spans x0.7-1.3 (level 1: x0.7); the shape is the cylinder, a capsule or a box (level 1: the
capsule); the start distribution stays the paper's. `camera` is what a palm camera meets (light, colours, pixel
noise, a camera mounted a little off), for O6 students (it changes nothing a state observation holds)."""

APPEARANCE: tuple[str, ...] = ("light_intensity", "object_color", "table_color", "image_noise", "camera_shift",
                               "camera_tilt", "table_pattern")  # fmt: skip
"""Options that change only what a camera sees, never the physics."""


@dataclass(frozen=True)
class DomainRandomization:
    """Ranges a reset draws from; every field None keeps the paper's world."""

    object_radius: tuple[float, float] | None = None
    """object radius (m; a box's half width)"""
    object_height: tuple[float, float] | None = None
    """object height (m; ignored for spheres)"""
    object_mass: tuple[float, float] | None = None
    """object mass (kg; the scene's is about 0.49 kg)"""
    object_friction: tuple[float, float] | None = None
    """sliding friction coefficient of the object (the scene's is 1)"""
    object_shapes: tuple[str, ...] | None = None
    """shapes drawn uniformly: cylinder, box, sphere, capsule"""
    transport_duration: tuple[float, float] | None = None
    """the reach's total time T (s; the paper's is 6: approach T/2, lift T/3)"""
    speed_profile: tuple[float, float] | None = None
    """exponent k of the approach's time warp s -> s^k (1: the minimum-jerk bell; < 1 arrives early and
    lingers, > 1 starts slowly and arrives fast)"""
    lateral_offset: tuple[float, float] | None = None
    """sideways shift of the start point (m), so the reach comes in at an angle to the palm normal"""
    tremor_amplitude: tuple[float, float] | None = None
    """amplitude of an 8-12 Hz tremor added to the hand path in a random direction (m)"""
    obs_noise: tuple[float, float] | None = None
    """standard deviation of Gaussian noise added to every observation element, in its own units"""
    obs_delay: tuple[int, int] | None = None
    """control steps by which observations arrive late (whole numbers)"""
    actuator_strength: tuple[float, float] | None = None
    """factor on the finger actuators' gain and torque limit"""
    light_intensity: tuple[float, float] | None = None
    """factor on the diffuse colour of the scene's lights"""
    object_color: tuple[float, float] | None = None
    """the object's red, green and blue, each drawn from this range"""
    table_color: tuple[float, float] | None = None
    """factor on each channel of the table's checker texture, drawn per channel"""
    image_noise: tuple[float, float] | None = None
    """standard deviation of Gaussian noise on every pixel of the camera image (fraction of full scale)"""
    camera_shift: tuple[float, float] | None = None
    """the palm camera mounted this far off its place, in a random direction (m)"""
    camera_tilt: tuple[float, float] | None = None
    """the palm camera turned this far about a random axis (rad)"""
    table_pattern: tuple[float, float] | None = None
    """repeats of the table's checker texture across the table (the scene's 8): the size of its squares"""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            if f.name == "object_shapes":
                shapes = (value,) if isinstance(value, str) else tuple(value)
                unknown = [s for s in shapes if s not in SHAPES]
                if not shapes or unknown:
                    raise ValueError(f"object_shapes={value!r}: choose from {', '.join(SHAPES)}")
                object.__setattr__(self, f.name, shapes)
                continue
            try:
                low, high = (float(v) for v in value)
            except (TypeError, ValueError):
                raise ValueError(f"{f.name}={value!r} must be a (low, high) pair") from None
            lo_limit, hi_limit = LIMITS[f.name]
            if not (math.isfinite(low) and math.isfinite(high)):
                raise ValueError(f"{f.name}={value!r} must be finite")
            if low > high:
                raise ValueError(f"{f.name}: low {low:g} > high {high:g}; give the range as (low, high)")
            if low < lo_limit or high > hi_limit:
                raise ValueError(f"{f.name}=({low:g}, {high:g}) must lie within [{lo_limit:g}, {hi_limit:g}]")
            if f.name == "obs_delay" and (low != int(low) or high != int(high)):
                raise ValueError(f"obs_delay={value!r} must be whole numbers of control steps")
            object.__setattr__(self, f.name, (low, high))

    @property
    def enabled(self) -> tuple[str, ...]:
        """Names of the options that are on."""
        return tuple(f.name for f in fields(self) if getattr(self, f.name) is not None)

    @classmethod
    def parse(cls, text: str) -> DomainRandomization:
        """From a preset name ("moderate"), a JSON object of option -> [low, high], or "" (off)."""
        import json

        text = text.strip()
        if not text:
            return cls()
        if text in PRESETS:
            return cls(**PRESETS[text])
        try:
            values = json.loads(text)
        except json.JSONDecodeError:
            raise ValueError(
                f"randomization {text!r} is neither a preset ({', '.join(PRESETS)}) nor a JSON object"
            ) from None
        if not isinstance(values, dict):
            raise ValueError(f"randomization {text!r} must be a JSON object of option -> [low, high]")
        return cls.from_dict(values)

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None) -> DomainRandomization:
        """From a mapping of option -> range (unknown names are refused in one line)."""
        values = dict(values or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown randomization option {unknown[0]!r}; choose from {', '.join(sorted(known))}")
        return cls(**values)

    @staticmethod
    def sample_names() -> tuple[str, ...]:
        """The keys of every `sample`: one per option."""
        return tuple(f.name for f in fields(DomainRandomization))

    def sample(self, rngs: dict[str, np.random.Generator]) -> dict[str, Any]:
        """One draw of every option (None where off), each from its own stream in `rngs`."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                out[f.name] = None
            elif f.name == "object_shapes":
                out[f.name] = value[int(rngs[f.name].integers(len(value)))]
            elif f.name == "obs_delay":
                out[f.name] = int(rngs[f.name].integers(int(value[0]), int(value[1]) + 1))
            elif f.name == "tremor_amplitude":
                rng = rngs[f.name]
                direction = rng.normal(size=3)
                out[f.name] = {
                    "amplitude": float(rng.uniform(*value)),
                    "frequency": float(rng.uniform(*TREMOR_FREQUENCY)),
                    "phase": float(rng.uniform(0, 2 * math.pi)),
                    "direction": direction / np.linalg.norm(direction),
                }
            elif f.name in ("object_color", "table_color"):
                out[f.name] = rngs[f.name].uniform(value[0], value[1], size=3).tolist()
            elif f.name in ("camera_shift", "camera_tilt"):
                rng = rngs[f.name]
                axis = rng.normal(size=3)
                out[f.name] = (float(rng.uniform(*value)) * axis / np.linalg.norm(axis)).tolist()
            else:
                out[f.name] = float(rngs[f.name].uniform(*value))
        return out


def option_streams(seed: int | None) -> dict[str, np.random.Generator]:
    """One independent generator per option (and one each for the catalogue's draw, the size estimate's error and
    the touch sensors), from the reset seed."""
    streams = {
        f.name: np.random.default_rng(None if seed is None else [seed, 0x5EED, i])
        for i, f in enumerate(fields(DomainRandomization))
    }
    streams["objects"] = np.random.default_rng(None if seed is None else [seed, 0x0B1EC7])  # the item of the catalogue
    streams["object_size_error"] = np.random.default_rng(None if seed is None else [seed, 0x512E])  # its estimate
    streams["touch"] = np.random.default_rng(None if seed is None else [seed, 0x70C4])  # the pressure sensors
    return streams


# The scene's own values, read once so every reset starts from them (the model writes are in env/model_draws.py; these
# stay here, where the pickles of 0.4 name them).
@dataclass(frozen=True)
class ObjectDefaults:
    """The scene's object, read once, so every reset starts from it."""

    geom_type: int
    size: np.ndarray
    rbound: float
    aabb: np.ndarray
    mass: float
    inertia: np.ndarray
    friction: np.ndarray

    @classmethod
    def read(cls, model: mujoco.MjModel, geom: int, body: int) -> ObjectDefaults:
        return cls(int(model.geom_type[geom]), model.geom_size[geom].copy(), float(model.geom_rbound[geom]),
                   model.geom_aabb[geom].copy(), float(model.body_mass[body]), model.body_inertia[body].copy(),
                   model.geom_friction[geom].copy())  # fmt: skip


@dataclass(frozen=True)
class AppearanceDefaults:
    """What the camera families change, as the scene has it, read once."""

    light_diffuse: np.ndarray
    object_rgba: np.ndarray
    table_rgba: np.ndarray
    table_texrepeat: np.ndarray
    camera_pos: np.ndarray
    camera_quat: np.ndarray

    @classmethod
    def read(cls, model: mujoco.MjModel, object_material: int, table_material: int, camera: int) -> AppearanceDefaults:
        """`camera` -1: the hand has no palm camera, and the camera fields go unused (`apply_appearance`)."""
        return cls(model.light_diffuse.copy(), model.mat_rgba[object_material].copy(),
                   model.mat_rgba[table_material].copy(), model.mat_texrepeat[table_material].copy(),
                   model.cam_pos[camera].copy(), model.cam_quat[camera].copy())  # fmt: skip
