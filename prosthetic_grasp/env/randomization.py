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
from prosthetic_grasp.env.settings import check_settings, option

SHAPES: tuple[str, ...] = ("cylinder", "box", "sphere", "capsule")
"""Objects a cylindrical (power) grasp can hold; all stand upright on the table."""

DEFAULT_OBJECT: dict[str, Any] = {
    "shape": "cylinder",
    "radius": sc.OBJECT_RADIUS,  # (m) cylinder/capsule/sphere radius, box half width
    "height": 2 * sc.OBJECT_HALF_HEIGHT,  # (m) full height (a sphere's is its diameter)
}

Range = tuple[float, float] | None
"""A family's (low, high), or None: off."""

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
    """Ranges a reset draws from; every field None keeps the paper's world. Each family's unit and the range it must
    lie within (keeping the world physical and graspable by this hand) are in its declaration."""

    object_radius: Range = option(None, "object radius (a box's half width)", unit="m", bounds=(0.01, 0.045))
    object_height: Range = option(None, "object height (ignored for spheres)", unit="m", bounds=(0.06, 0.40))
    object_mass: Range = option(None, "object mass (the scene's is about 0.49 kg)", unit="kg", bounds=(0.01, 3.0))
    object_friction: Range = option(None, "sliding friction coefficient of the object (the scene's is 1)",
                                    bounds=(0.05, 3.0))  # fmt: skip
    object_shapes: tuple[str, ...] | None = option(None, "shapes drawn uniformly", choices=SHAPES)
    transport_duration: Range = option(None, "the reach's total time T (the paper's is 6: approach T/2, lift T/3)",
                                       unit="s", bounds=(3.0, 12.0))  # fmt: skip
    speed_profile: Range = option(None, "exponent k of the approach's time warp s -> s^k (1: the minimum-jerk bell; "
                                  "< 1 arrives early and lingers, > 1 starts slowly and arrives fast)",
                                  bounds=(0.5, 2.0))  # fmt: skip
    lateral_offset: Range = option(None, "sideways shift of the start point, so the reach comes in at an angle to the "
                                   "palm normal", unit="m", bounds=(-0.15, 0.15))  # fmt: skip
    tremor_amplitude: Range = option(None, "amplitude of an 8-12 Hz tremor added to the hand path in a random "
                                     "direction", unit="m", bounds=(0.0, 0.02))  # fmt: skip
    obs_noise: Range = option(None, "standard deviation of Gaussian noise added to every observation element, in its "
                              "own units", bounds=(0.0, 1.0))  # fmt: skip
    obs_delay: tuple[int, int] | None = option(None, "control steps by which observations arrive late",
                                               unit="control steps", bounds=(0, 10))  # fmt: skip
    actuator_strength: Range = option(None, "factor on the finger actuators' gain and torque limit", unit="x",
                                      bounds=(0.1, 3.0))  # fmt: skip
    light_intensity: Range = option(None, "factor on the diffuse colour of the scene's lights", unit="x",
                                    bounds=(0.2, 2.0))  # fmt: skip
    object_color: Range = option(None, "the object's red, green and blue, each drawn from this range",
                                 bounds=(0.0, 1.0))  # fmt: skip
    table_color: Range = option(None, "factor on each channel of the table's checker texture, drawn per channel",
                                unit="x", bounds=(0.0, 1.0))  # fmt: skip
    image_noise: Range = option(None, "standard deviation of Gaussian noise on every pixel of the camera image "
                                "(fraction of full scale)", bounds=(0.0, 0.2))  # fmt: skip
    camera_shift: Range = option(None, "the palm camera mounted this far off its place, in a random direction",
                                 unit="m", bounds=(0.0, 0.01))  # fmt: skip
    camera_tilt: Range = option(None, "the palm camera turned this far about a random axis", unit="rad",
                                bounds=(0.0, 0.2))  # fmt: skip
    table_pattern: Range = option(None, "repeats of the table's checker texture across the table (the scene's 8): "
                                  "the size of its squares", bounds=(1.0, 32.0))  # fmt: skip

    def __post_init__(self) -> None:
        check_settings(self)  # (each range within LIMITS, the shapes among SHAPES: settings.SettingError, a ValueError)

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


LIMITS: dict[str, tuple[float, float]] = {
    f.name: f.metadata["bounds"] for f in fields(DomainRandomization) if f.metadata["bounds"]
}
"""Each family's allowed range (its declaration's bounds): what keeps the world physical and graspable by this hand."""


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
