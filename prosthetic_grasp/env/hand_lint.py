"""What a new hand's model file gets wrong without MuJoCo saying so: the traps `hand check` reports.

Each check returns one line per problem. `model_errors` are refused when the hand loads (env/hands.py): the task
would run, but not with the hand the file describes. `model_warnings` are printed by `hand check`: the model
works, perhaps not as its author meant.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Collection, Sequence
from pathlib import Path

import mujoco
import numpy as np

ACTUATOR_TAGS: tuple[str, ...] = ("general", "motor", "position", "velocity", "intvelocity", "damper", "cylinder",
                                  "muscle", "adhesion")  # fmt: skip
"""The elements that set a default class's one actuator default (MuJoCo keeps the last of them)."""
SCENE_DEFAULT_TAGS: tuple[str, ...] = ("geom", "joint", "pair")
"""Defaults of the main class that the scene's table and object (a geom, a free joint) would inherit."""


def _main_defaults(root: ET.Element) -> list[ET.Element]:
    """The elements the hand file sets in MuJoCo's main default class (not in a named class)."""
    top = root.find("default")
    return [] if top is None else [e for e in top if e.tag != "default"]


def model_errors(root: ET.Element, path: Path) -> list[str]:
    """Problems of a hand's MJCF (parsed, `root`) that the load refuses."""
    errors = []
    for element in _main_defaults(root):
        if element.tag in SCENE_DEFAULT_TAGS and element.attrib:
            names = ", ".join(sorted(element.attrib))
            errors.append(f"hand model {path}: its top-level <default> sets {element.tag} {names}, which the "
                          f"scene's table and object would take too; move it into a <default class=...> that "
                          f"the hand's bodies name (childclass)")  # fmt: skip
    return errors


def model_warnings(root: ET.Element, path: Path) -> list[str]:
    """Problems of a hand's MJCF that `hand check` warns about: the model loads, not as its author meant."""
    warnings = []
    option = root.find("option")
    if option is not None:
        settings = ", ".join(f"{k}={v}" for k, v in sorted(option.attrib.items())) or "<option>"
        warnings.append(f"the scene drops the hand file's <option> ({settings}): the task's physics options are "
                        "the scene's (assets/scene.xml)")  # fmt: skip
    classes_with_actuators = set()
    for default in root.iter("default"):
        kinds = [e.tag for e in default if e.tag in ACTUATOR_TAGS]
        name = default.get("class", "main")
        if kinds:
            classes_with_actuators.add(name)
        if len(kinds) > 1:
            warnings.append(f"default class {name!r} sets {len(kinds)} actuator defaults ({', '.join(kinds)}); "
                            f"MuJoCo keeps one a class (the last, {kinds[-1]}), so what the others set (a "
                            "position kp, say) is lost: give each kind its own class (see each servo's gains "
                            "above)")  # fmt: skip
    named = classes_with_actuators - {"main"}
    section = root.find("actuator")
    for actuator in [] if section is None or not named else section:
        if actuator.tag in ACTUATOR_TAGS and "class" not in actuator.attrib:
            warnings.append(f"actuator {actuator.get('name', actuator.tag)!r} names no class, so it takes none of "
                            f"the actuator defaults of class(es) {', '.join(sorted(named))} (childclass applies "
                            "to bodies, not to actuators): give it class=...")  # fmt: skip
    return warnings


def is_velocity_servo(model: mujoco.MjModel, actuator: int) -> bool:
    """MuJoCo's <velocity>: force kv (ctrl - qdot), no activation dynamics, the gain kv > 0."""
    gain, bias = model.actuator_gainprm[actuator], model.actuator_biasprm[actuator]
    return (int(model.actuator_dyntype[actuator]) == int(mujoco.mjtDyn.mjDYN_NONE)
            and int(model.actuator_gaintype[actuator]) == int(mujoco.mjtGain.mjGAIN_FIXED)
            and gain[0] > 0 and bias[0] == 0 and bias[1] == 0 and np.isclose(bias[2], -gain[0]))  # fmt: skip


def compiled_errors(model: mujoco.MjModel, actuators: Sequence[str], path: Path) -> list[str]:
    """Problems of the compiled scene that the load refuses: finger `actuators` that are not velocity servos."""
    return [f"hand model {path}: finger actuator {name!r} is not a velocity servo (<velocity kv=...>): the task "
            "commands each finger's speed and scales kv for weaker hands"
            for name in actuators if not is_velocity_servo(model, model.actuator(name).id)]  # fmt: skip


def compiled_warnings(model: mujoco.MjModel, root_body: str, declared: Collection[str]) -> list[str]:
    """Hinges and slides of the hand (under `root_body`) that are not `declared` (observed or held)."""
    root = model.body(root_body).id
    one_dof = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    left_out = [model.joint(j).name or f"#{j}" for j in range(model.njnt)
                if int(model.body_rootid[model.jnt_bodyid[j]]) == root and int(model.jnt_type[j]) in one_dof
                and model.joint(j).name not in declared]  # fmt: skip
    if not left_out:
        return []
    return [f"the hand's joint(s) {', '.join(left_out)} are in the model but not in the declaration's joints (nor "
            "held): the policy does not observe them"]  # fmt: skip
