"""Hands: what the environment, the observation sets, the expert and the synergy need to know about a hand.

A hand is two files: an MJCF model of the hand alone (its root body, joints, actuators, couplings, meshes)
and a TOML declaration beside it naming what the task reads from the model (`HandSpec`). `compose_scene`
puts the hand into the scene (`assets/scene.xml`: table, object, the human's mocap body and the weld that
carries the hand). The built-in hands live in `assets/hands/<name>/`; `hand="PATH"` takes any declaration.

The root body's frame is the hand frame every part of the task assumes: origin at the palm centre, +x the
direction of the approach (towards the object; ours approaches along its palm normal), +z up. The recipe for a
new hand is in docs/hands.md; `prosthetic-grasp hand check PATH` validates one.
"""

from __future__ import annotations

import math
import tomllib
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from prosthetic_grasp.env.hand_lint import compiled_errors, model_errors
from prosthetic_grasp.env.mjcf_files import resolve_files

ASSETS: Path = Path(str(resources.files("prosthetic_grasp.env") / "assets"))
SCENE_XML: Path = ASSETS / "scene.xml"
HANDS_DIR: Path = ASSETS / "hands"
PAPER_STROKE_TIME: float = 1.57  # (s) the paper's hand open -> closed at full command (SPEC 1)
BUILTIN_HANDS: tuple[str, ...] = ("ours", "authors")
"""Hands shipped with the package: `hand="ours"` (the default) and `hand="authors"` (the paper authors' model)."""

SCENE_ROOT_BODY: str = "hand"  # the body the scene's weld carries, before a declaration renames it
CARRY_WELD: str = "hand_carry"
MERGED_SECTIONS: tuple[str, ...] = ("asset", "default", "worldbody", "contact", "tendon", "equality", "actuator",
                                    "sensor")  # fmt: skip
"""The sections of a hand's model file that go into the scene (in this order after the scene's own)."""


class HandError(ValueError):
    """A hand name, declaration or model that cannot work, in one line naming what is missing or wrong."""


@dataclass(frozen=True)
class HeldJoint:
    """A joint a position servo holds still at `value` (rad), set there at reset (e.g. a thumb's rotation)."""

    joint: str
    actuator: str
    value: float


@dataclass(frozen=True)
class HandSpec:
    """One hand's declaration (its `hand.toml`), read once.

    Attributes:
        name: "ours", "authors" or the declaration's path.
        model_file: the hand's MJCF file.
        root_body: the hand's root body, carried by the human; its frame is the hand frame (module doc).
        palm_site: a site at the palm centre (r_rel and the distances are measured from it).
        camera: O6's palm camera ("" if the hand has none).
        fingers: the digits, in the order of per-finger actions and of `actuators`.
        joints: every hinge of the hand, in observation order.
        proximal_joints: the joint each finger's servo drives; closure h is read from them.
        actuators: one velocity servo per finger (in any order in the model: they are found by name).
        open, closed: each proximal joint's angle fully open and fully closed (rad).
        full_stroke_time: a digit goes open -> closed in this time at full command (s).
        initial_closure: closure at reset.
        grasp_offset: the object's axis relative to the palm centre at the end of the approach, (forward along
            the approach, hand +x; lateral along hand +y) (m).
        held: joints held still by a position servo.
        touch_sites: sites whose volumes are pressure sensors (fingertips, palm), in the order of the touch
            readings (env/touch.py); () when the hand has none.
        expert: the scripted expert's parameters this hand needs instead of the paper's (eq. 5: gain, h_open,
            h_closed, critical_distance, close_distance) as its `[expert]` table declares them, (name, value)
            pairs; () for none (`expert_parameters` gives them as keyword arguments).
    """

    name: str
    model_file: Path
    root_body: str
    palm_site: str
    camera: str
    fingers: tuple[str, ...]
    joints: tuple[str, ...]
    proximal_joints: tuple[str, ...]
    actuators: tuple[str, ...]
    open: tuple[float, ...]
    closed: tuple[float, ...]
    full_stroke_time: float
    initial_closure: float
    grasp_offset: tuple[float, float]
    held: tuple[HeldJoint, ...] = ()
    touch_sites: tuple[str, ...] = ()
    expert: tuple[tuple[str, float], ...] = ()

    @property
    def expert_parameters(self) -> dict[str, float]:
        """The `[expert]` table as keyword arguments of the scripted expert."""
        return dict(self.expert)

    @property
    def slowdown(self) -> float:
        """How many times slower than the paper's hand this one closes (>= 1; 1 for one as fast or faster): a
        hand that declares no `[expert]` gets eq. (5) retimed by it (expert/scripted_expert.py)."""
        return 1.0 if self.expert else max(1.0, self.full_stroke_time / PAPER_STROKE_TIME)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def n_fingers(self) -> int:
        return len(self.fingers)

    def closing_ctrl(self, model: mujoco.MjModel) -> np.ndarray:
        """Each finger servo's control at full closing command: its joint's range per `full_stroke_time`,
        divided by the actuator's gear (a geared -1 servo closes a negative-going joint with a positive speed)."""
        gear = np.array([model.actuator(a).gear[0] for a in self.actuators])
        return (np.array(self.closed) - np.array(self.open)) / self.full_stroke_time / gear


def hand_choices() -> str:
    return f"{', '.join(BUILTIN_HANDS)} or a path to a hand declaration (hand.toml)"


def declaration_path(hand: str) -> Path:
    """The declaration file of `hand` (a built-in name or a path), or HandError."""
    if hand in BUILTIN_HANDS:
        return HANDS_DIR / hand / "hand.toml"
    path = Path(hand).expanduser()
    if path.is_dir() and (path / "hand.toml").is_file():
        return path / "hand.toml"
    if not path.is_file():
        raise HandError(f"unknown hand {hand!r}; choose {hand_choices()}")
    return path


@cache
def load_hand(hand: str = "ours") -> HandSpec:
    """The declaration of `hand` ("ours", "authors", or a declaration's path), checked against its model."""
    path = declaration_path(hand)
    try:
        raw = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise HandError(f"hand declaration {path} is not valid TOML: {exc}") from None
    spec = _spec_from(raw, hand, path)
    check_model(spec, build_model(spec))
    return spec


def _spec_from(raw: dict[str, Any], name: str, path: Path) -> HandSpec:
    required = ("model", "palm_site", "fingers", "joints", "proximal_joints", "actuators", "open", "closed",
                "full_stroke_time", "grasp_offset")  # fmt: skip
    missing = [key for key in required if key not in raw]
    if missing:
        raise HandError(f"hand declaration {path} lacks {', '.join(missing)} (see docs/hands.md)")
    unknown = sorted(set(raw) - {*required, "root_body", "camera", "initial_closure", "held", "touch_sites", "expert"})
    if unknown:
        raise HandError(f"hand declaration {path} has unknown key {unknown[0]!r} (see docs/hands.md)")
    model_file = (path.parent / raw["model"]).resolve()
    if not model_file.is_file():
        raise HandError(f"hand declaration {path}: model file {model_file} does not exist")
    fingers = _names(raw, "fingers", path)
    n = len(fingers)
    per_finger = {key: _names(raw, key, path) for key in ("proximal_joints", "actuators")}
    numbers = {key: _numbers(raw, key, path) for key in ("open", "closed")}
    for key, values in {**per_finger, **numbers}.items():
        if len(values) != n:
            raise HandError(f"hand declaration {path}: {key} has {len(values)} entries, one per finger needs {n}")
    offset = _numbers(raw, "grasp_offset", path)
    stroke = raw["full_stroke_time"]
    if len(offset) != 2:
        raise HandError(f"hand declaration {path}: grasp_offset must be [forward, lateral] (m)")
    if not isinstance(stroke, int | float) or not math.isfinite(stroke) or stroke <= 0:
        raise HandError(f"hand declaration {path}: full_stroke_time must be a number of seconds > 0")
    initial = raw.get("initial_closure", 0.5)
    if not isinstance(initial, int | float) or not 0.0 <= initial <= 1.0:
        raise HandError(f"hand declaration {path}: initial_closure must be in [0, 1]")
    held = []
    for entry in raw.get("held", []):
        if not isinstance(entry, dict) or set(entry) != {"joint", "actuator", "value"}:
            raise HandError(f"hand declaration {path}: each [[held]] needs joint, actuator and value")
        held.append(HeldJoint(str(entry["joint"]), str(entry["actuator"]), float(entry["value"])))
    touch = _names(raw, "touch_sites", path) if "touch_sites" in raw else ()
    if len(set(touch)) != len(touch):
        raise HandError(f"hand declaration {path}: touch_sites names a site twice")
    return HandSpec(
        name=name, model_file=model_file, root_body=str(raw.get("root_body", SCENE_ROOT_BODY)),
        palm_site=str(raw["palm_site"]), camera=str(raw.get("camera", "")), fingers=fingers,
        joints=_names(raw, "joints", path), proximal_joints=per_finger["proximal_joints"],
        actuators=per_finger["actuators"], open=numbers["open"], closed=numbers["closed"],
        full_stroke_time=float(stroke), initial_closure=float(initial), grasp_offset=(offset[0], offset[1]),
        held=tuple(held), touch_sites=touch, expert=_expert(raw.get("expert", {}), path),
    )  # fmt: skip


EXPERT_KEYS: dict[str, tuple[float, float]] = {
    "gain": (1e-3, 1e3),  # K, command per unit of closure error
    "h_open": (0.0, 1.0),  # closure while approaching: 0 is `open`, 1 is `closed`
    "h_closed": (0.0, 1.0),  # closure towards which it closes
    "critical_distance": (0.0, 1.0),  # d_c, of the normalized distance
    "close_distance": (0.0, 0.5),  # m from the palm centre to the object's axis
}
"""What a hand's `[expert]` table may set, with the range each value must lie in. Closures are fractions of
the way from the declared `open` to `closed` angles, so any closure in [0, 1] is within the joints' ranges."""


def _expert(table: Any, path: Path) -> tuple[tuple[str, float], ...]:
    if not isinstance(table, dict):
        raise HandError(f"hand declaration {path}: [expert] must be a table of {', '.join(EXPERT_KEYS)}")
    for key, value in table.items():
        if key not in EXPERT_KEYS:
            raise HandError(f"hand declaration {path}: [expert] has unknown key {key!r}; it may set "
                            f"{', '.join(EXPERT_KEYS)}")  # fmt: skip
        low, high = EXPERT_KEYS[key]
        if not isinstance(value, int | float) or not math.isfinite(value) or not low <= value <= high:
            raise HandError(f"hand declaration {path}: [expert] {key} = {value!r} is outside [{low:g}, {high:g}]")
    return tuple((key, float(value)) for key, value in table.items())


def _names(raw: dict[str, Any], key: str, path: Path) -> tuple[str, ...]:
    values = raw.get(key)
    if not isinstance(values, list) or not values or not all(isinstance(v, str) and v for v in values):
        raise HandError(f"hand declaration {path}: {key} must be a non-empty list of names")
    return tuple(values)


def _numbers(raw: dict[str, Any], key: str, path: Path) -> tuple[float, ...]:
    values = raw.get(key)
    if not isinstance(values, list) or not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
        raise HandError(f"hand declaration {path}: {key} must be a list of finite numbers")
    return tuple(float(v) for v in values)


# --------------------------------------------------------------------------------------------------
@cache
def compose_scene(spec: HandSpec) -> str:
    """The scene's MJCF with the hand's model file merged in (mesh and texture files as absolute paths)."""
    scene = ET.parse(SCENE_XML).getroot()
    try:
        hand = ET.parse(spec.model_file).getroot()
    except ET.ParseError as exc:
        raise HandError(f"hand model {spec.model_file} is not XML: {exc}") from None
    if hand.tag != "mujoco":
        raise HandError(f"hand model {spec.model_file} is not an MJCF file (its root is <{hand.tag}>, not <mujoco>)")
    compiler = hand.find("compiler")
    if compiler is not None and compiler.get("angle", "radian") != "radian":
        raise HandError(f"hand model {spec.model_file}: write angles in radians (compiler angle='radian')")
    try:
        resolve_files(hand, spec.model_file.parent)
    except ValueError as exc:
        raise HandError(f"hand model {spec.model_file}: {exc}") from None
    errors = model_errors(hand, spec.model_file)
    if errors:
        raise HandError(errors[0])
    for section in MERGED_SECTIONS:
        part = hand.find(section)
        if part is None:
            continue
        target = scene.find(section)
        if target is None:
            target = ET.SubElement(scene, section)
        target.extend(list(part))
    for weld in scene.iter("weld"):
        if weld.get("name") == CARRY_WELD:
            weld.set("body2", spec.root_body)
    return ET.tostring(scene, encoding="unicode")


def build_model(spec: HandSpec, edit: Callable[[mujoco.MjSpec], None] | None = None) -> mujoco.MjModel:
    """The compiled scene with `spec`'s hand (changed by `edit` first, if given: a compliant arm, a mug's
    handle), or HandError naming what MuJoCo refused."""
    try:
        if edit is None:
            return mujoco.MjModel.from_xml_string(compose_scene(spec))
        scene = mujoco.MjSpec.from_string(compose_scene(spec))
        edit(scene)
        return scene.compile()
    except ValueError as exc:
        first = str(exc).strip().splitlines()
        raise HandError(f"hand model {spec.model_file} does not compile in the scene: {' '.join(first[:2])}") from None


def check_model(spec: HandSpec, model: mujoco.MjModel) -> None:
    """HandError naming the first thing the declaration needs that the model lacks or contradicts."""
    where = f"hand model {spec.model_file}"

    def lookup(kind: str, name: str) -> Any:
        try:
            return getattr(model, kind)(name)
        except KeyError:
            raise HandError(f"{where} has no {kind} named {name!r} (declared in the hand's declaration)") from None

    root = lookup("body", spec.root_body)
    if root.parentid[0] != 0:
        raise HandError(f"{where}: the root body {spec.root_body!r} must be a child of the worldbody")
    free_type = int(mujoco.mjtJoint.mjJNT_FREE)
    free = [j for j in range(model.njnt) if model.jnt_bodyid[j] == root.id and int(model.jnt_type[j]) == free_type]
    if len(free) != 1:
        raise HandError(f"{where}: the root body {spec.root_body!r} needs exactly one free joint (<freejoint/>)")
    if model.body_mocapid[root.id] != -1:
        raise HandError(f"{where}: the root body {spec.root_body!r} must not be a mocap body")

    def in_hand(body_id: int) -> bool:
        return int(model.body_rootid[body_id]) == root.id

    site = lookup("site", spec.palm_site)
    if not in_hand(int(site.bodyid[0])):
        raise HandError(f"{where}: the palm site {spec.palm_site!r} is not on the hand")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    away = 1000 * float(np.linalg.norm(data.site_xpos[site.id] - data.xpos[root.id]))
    if away > 1.0:
        raise HandError(f"{where}: the palm site {spec.palm_site!r} is {away:.1f} mm from the root body's origin; "
                        "put the root body's frame at the palm centre (docs/hands.md)")  # fmt: skip
    if spec.camera and not in_hand(int(lookup("camera", spec.camera).bodyid[0])):
        raise HandError(f"{where}: the camera {spec.camera!r} is not on the hand")
    for name in spec.joints:
        joint = lookup("joint", name)
        if int(joint.type[0]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise HandError(f"{where}: joint {name!r} must be a hinge or a slide (one degree of freedom)")
        if not in_hand(int(joint.bodyid[0])):
            raise HandError(f"{where}: joint {name!r} is not on the hand")
    if len(set(spec.joints)) != len(spec.joints):
        raise HandError(f"{where}: the declaration lists a joint twice in joints")
    for name, lo, hi in zip(spec.proximal_joints, spec.open, spec.closed):
        if name not in spec.joints:
            raise HandError(f"{where}: proximal joint {name!r} is not among the declared joints")
        low, high = model.joint(name).range
        if lo == hi or not (low - 1e-9 <= min(lo, hi) and max(lo, hi) <= high + 1e-9):
            raise HandError(f"{where}: joint {name!r} open {lo:g} / closed {hi:g} must differ and lie in its range "
                            f"[{low:g}, {high:g}] rad")  # fmt: skip
    for name, joint in zip(spec.actuators, spec.proximal_joints):
        act = lookup("actuator", name)
        if int(act.trntype[0]) != int(mujoco.mjtTrn.mjTRN_JOINT) or act.trnid[0] != model.joint(joint).id:
            raise HandError(f"{where}: actuator {name!r} must drive joint {joint!r}")
    errors = compiled_errors(model, spec.actuators, spec.model_file)
    if errors:
        raise HandError(errors[0])
    for held in spec.held:
        joint, act = lookup("joint", held.joint), lookup("actuator", held.actuator)
        if act.trnid[0] != joint.id:
            raise HandError(f"{where}: held actuator {held.actuator!r} must drive joint {held.joint!r}")
    for name in spec.touch_sites:
        if not in_hand(int(lookup("site", name).bodyid[0])):
            raise HandError(f"{where}: the touch site {name!r} is not on the hand")
    joint_couplings(model, spec)


def finger_actuators(model: mujoco.MjModel, spec: HandSpec) -> slice | np.ndarray:
    """The finger servos' indices in finger order: a slice where the model has them consecutive in that order
    (the built-in hands), else their indices by name."""
    ids = [model.actuator(name).id for name in spec.actuators]
    if ids == list(range(ids[0], ids[0] + len(ids))):
        return slice(ids[0], ids[0] + len(ids))
    return np.array(ids, dtype=np.intp)


Coupling = tuple[int, int, np.ndarray, bool]
"""(target qpos address, source qpos address, MuJoCo's polycoef c0..c4, inverse): see `joint_couplings`."""


def joint_couplings(model: mujoco.MjModel, spec: HandSpec) -> list[Coupling]:
    """Each joint equality that ties a joint to a finger's driven joint, or to a joint so tied (a dip tied to a
    pip tied to the driven joint), in the order they can be set: q1 = c0 + c1 q2 + ... + c4 q2^4 sets joint1
    from a known joint2; a known joint1 is solved for joint2 (inverse), which needs a linear polynomial, or
    HandError."""
    known = {model.joint(name).id for name in spec.proximal_joints}
    ties = [e for e in range(model.neq) if int(model.eq_type[e]) == int(mujoco.mjtEq.mjEQ_JOINT)
            and model.eq_obj2id[e] >= 0]  # fmt: skip
    couplings: list[Coupling] = []
    while ties:  # each pass sets the joints tied to those already known
        ready = [e for e in ties if (int(model.eq_obj1id[e]) in known) != (int(model.eq_obj2id[e]) in known)]
        if not ready:
            break
        for e in ready:
            j1, j2 = int(model.eq_obj1id[e]), int(model.eq_obj2id[e])
            poly = model.eq_data[e, :5].copy()
            if j2 in known:
                couplings.append((int(model.jnt_qposadr[j1]), int(model.jnt_qposadr[j2]), poly, False))
                known.add(j1)
                continue
            if poly[1] == 0 or np.any(poly[2:] != 0):
                name = model.equality(e).name
                raise HandError(f"hand model {spec.model_file}: coupling {name!r} ties a driven joint1 to its "
                                "joint2, so it must be linear (polycoef c0 c1 0 0 0, c1 != 0)")  # fmt: skip
            couplings.append((int(model.jnt_qposadr[j2]), int(model.jnt_qposadr[j1]), poly, True))
            known.add(j2)
        ties = [e for e in ties if e not in ready]
    return couplings
