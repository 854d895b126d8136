"""Writing an episode's draws (env/randomization.py) into the compiled model: the object's shape, size, mass and
friction, the finger actuators' strength, and the camera families (lights, colours, the camera's mounting). Each
reads the scene's own values once (`ObjectDefaults`, `AppearanceDefaults`) so a reset starts from them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from prosthetic_grasp.env import scene_constants as sc
from prosthetic_grasp.env.randomization import (
    DEFAULT_OBJECT,
    SHAPES,
    SPHERE_RADIUS,
    AppearanceDefaults,
    ObjectDefaults,
)


def object_geometry(shape: str, radius: float, height: float) -> tuple[int, np.ndarray, float, np.ndarray, float]:
    """MuJoCo type, size, bounding radius, box half-extents and standing centre height of an object."""
    half = height / 2
    g = mujoco.mjtGeom
    r = radius
    if shape == "cylinder":
        return int(g.mjGEOM_CYLINDER), np.array([r, half, 0]), math.hypot(r, half), np.array([r, r, half]), half
    if shape == "box":
        bound = math.sqrt(2 * r * r + half * half)
        return int(g.mjGEOM_BOX), np.array([r, r, half]), bound, np.array([r, r, half]), half
    if shape == "capsule":
        cyl = max(half - r, 0.0)  # the capsule is `height` tall overall
        return int(g.mjGEOM_CAPSULE), np.array([r, cyl, 0]), cyl + r, np.array([r, r, cyl + r]), cyl + r
    if shape == "sphere":
        return int(g.mjGEOM_SPHERE), np.array([r, 0, 0]), r, np.array([r, r, r]), r
    raise ValueError(f"unknown shape {shape!r}; choose from {', '.join(SHAPES)}")


def solid_volume_and_inertia(shape: str, radius: float, height: float) -> tuple[float, np.ndarray]:
    """Volume (m^3) and principal inertia per unit mass (m^2) of a solid, uniform object."""
    h, r = height, radius
    if shape == "cylinder":
        return math.pi * r * r * h, np.array([(3 * r * r + h * h) / 12, (3 * r * r + h * h) / 12, r * r / 2])
    if shape == "box":
        w = 2 * r
        return w * w * h, np.array([(w * w + h * h) / 12, (w * w + h * h) / 12, w * w / 6])
    if shape == "sphere":
        return 4 / 3 * math.pi * r**3, np.full(3, 0.4 * r * r)
    # capsule: approximated by a cylinder of the same overall height (within a few % for these sizes).
    return solid_volume_and_inertia("cylinder", r, h)


@dataclass(frozen=True)
class PlacedObject:
    """What the reach needs to know about the object of this episode."""

    rest_height: float
    """centre height standing on the table (m)"""
    radius: float
    """distance of its surface from its axis towards the hand (m; a box faces the hand, see the environment)"""
    height: float
    """overall height (m)"""


def apply_object(model: mujoco.MjModel, geom: int, body: int, defaults: ObjectDefaults, sample: dict) -> PlacedObject:
    """Write the object of `sample` into the model."""
    shape = sample["object_shapes"] or DEFAULT_OBJECT["shape"]
    radius = sample["object_radius"] or (SPHERE_RADIUS if shape == "sphere" else DEFAULT_OBJECT["radius"])
    height = sample["object_height"] or DEFAULT_OBJECT["height"]
    if shape == "sphere":
        height = 2 * radius
    changed = shape != "cylinder" or radius != DEFAULT_OBJECT["radius"] or height != DEFAULT_OBJECT["height"]
    if not changed and sample["object_mass"] is None and sample["object_friction"] is None:
        _restore_object(model, geom, body, defaults)
        return PlacedObject(sc.OBJECT_REST_HEIGHT, sc.OBJECT_RADIUS, 2 * sc.OBJECT_HALF_HEIGHT)
    gtype, size, rbound, aabb_half, rest = object_geometry(shape, radius, height)
    model.geom_type[geom] = gtype
    model.geom_size[geom] = size
    model.geom_rbound[geom] = rbound
    model.geom_aabb[geom] = np.concatenate([np.zeros(3), aabb_half])
    volume, unit_inertia = solid_volume_and_inertia(shape, radius, height)
    density = defaults.mass / solid_volume_and_inertia("cylinder", sc.OBJECT_RADIUS, 2 * sc.OBJECT_HALF_HEIGHT)[0]
    mass = sample["object_mass"] if sample["object_mass"] is not None else density * volume
    model.body_mass[body] = mass
    model.body_inertia[body] = mass * unit_inertia
    friction = defaults.friction.copy()
    if sample["object_friction"] is not None:
        friction[0] = sample["object_friction"]
    model.geom_friction[geom] = friction
    # MuJoCo combines two geoms' friction by the larger one, and the hand's and table's are 1: the object's own
    # coefficient governs its contacts only with a higher priority.
    model.geom_priority[geom] = 0 if sample["object_friction"] is None else 1
    return PlacedObject(rest, radius, height)


def _restore_object(model: mujoco.MjModel, geom: int, body: int, d: ObjectDefaults) -> None:
    model.geom_type[geom] = d.geom_type
    model.geom_size[geom] = d.size
    model.geom_rbound[geom] = d.rbound
    model.geom_aabb[geom] = d.aabb
    model.body_mass[body] = d.mass
    model.body_inertia[body] = d.inertia
    model.geom_friction[geom] = d.friction
    model.geom_priority[geom] = 0


def apply_actuator_strength(model: mujoco.MjModel, actuators: slice | np.ndarray, gain: np.ndarray, force: np.ndarray,
                            factor: float | None) -> None:  # fmt: skip
    """Scale the finger velocity servos' gain kv and torque limit by `factor` (None: the scene's)."""
    f = 1.0 if factor is None else factor
    model.actuator_gainprm[actuators, 0] = gain * f
    model.actuator_biasprm[actuators, 2] = -gain * f
    model.actuator_forcerange[actuators] = force * f


def apply_appearance(model: mujoco.MjModel, object_material: int, table_material: int, camera: int,
                     defaults: AppearanceDefaults, sample: dict[str, Any]) -> None:  # fmt: skip
    """Write the camera families of `sample` (lights, colours, the camera's mounting) into the model."""
    light = sample["light_intensity"]
    model.light_diffuse[:] = defaults.light_diffuse * (1.0 if light is None else light)
    model.mat_rgba[object_material] = defaults.object_rgba
    if sample["object_color"] is not None:
        model.mat_rgba[object_material, :3] = sample["object_color"]
    model.mat_rgba[table_material] = defaults.table_rgba
    if sample["table_color"] is not None:
        model.mat_rgba[table_material, :3] = defaults.table_rgba[:3] * np.asarray(sample["table_color"])
    pattern = sample["table_pattern"]
    model.mat_texrepeat[table_material] = defaults.table_texrepeat if pattern is None else (pattern, pattern)
    if camera < 0:  # a hand without a palm camera: no mounting to move (and cam_pos[-1] is a scene camera)
        return
    shift = sample["camera_shift"]
    model.cam_pos[camera] = defaults.camera_pos + (0.0 if shift is None else np.asarray(shift))
    quat = defaults.camera_quat.copy()
    if sample["camera_tilt"] is not None:
        turn = np.empty(4)
        rotvec = np.asarray(sample["camera_tilt"], dtype=np.float64)
        angle = float(np.linalg.norm(rotvec))
        if angle > 0:
            mujoco.mju_axisAngle2Quat(turn, rotvec / angle, angle)
            mujoco.mju_mulQuat(quat, defaults.camera_quat, turn)
    model.cam_quat[camera] = quat
