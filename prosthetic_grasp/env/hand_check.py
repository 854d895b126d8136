"""`prosthetic-grasp hand check PATH`: load a hand, check what the task needs of it, and report what it found."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

import mujoco
import numpy as np

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.hand_lint import compiled_warnings, model_warnings
from prosthetic_grasp.env.hands import HandError, HandSpec, load_hand
from prosthetic_grasp.env.mjcf_files import resolve_files
from prosthetic_grasp.env.observations import OBS_SETS, obs_set_size, sensed_size

RESETS: int = 20  # start poses checked for contact with the table and the object


def hand_report(hand: str, resets: int = RESETS) -> dict[str, Any]:
    """What `hand` (a built-in name or a declaration's path) declares and how its model sits in the scene;
    HandError when the declaration, the model or a start pose cannot work."""
    spec = load_hand(hand)
    env = ProstheticGraspEnv(hand=hand)
    m, d = env.model, env.data
    root = m.body(spec.root_body).id
    env.reset(seed=0)
    palm = d.site_xpos[env.scene.palm_site] - d.xpos[root]
    closure_at_reset = env.closure()
    in_hand = [g for g in range(m.ngeom) if int(m.body_rootid[m.geom_bodyid[g]]) == root]
    worst: dict[str, float] = {"table": np.inf, "object": np.inf}
    self_contacts = 0
    for seed in range(resets):
        env.reset(seed=seed)
        for c in d.contact[: d.ncon]:
            ours = [g in in_hand for g in (c.geom1, c.geom2)]
            if all(ours):
                self_contacts += 1
            elif any(ours):
                other = c.geom2 if ours[0] else c.geom1
                name = "object" if other == env.scene.object_geom else "table"
                worst[name] = min(worst[name], float(c.dist))
    for name, dist in worst.items():
        if dist < 0:
            raise HandError(f"hand {hand!r} starts inside the {name} ({-1000 * dist:.1f} mm deep) at a reset; move its "
                            f"geometry, its grasp_offset or its initial_closure")  # fmt: skip
    ctrl = spec.closing_ctrl(m)
    report = {
        "hand": spec.name,
        "declaration": str(spec.model_file.parent),
        "model": str(spec.model_file),
        "mass_kg": round(float(m.body_subtreemass[root]), 4),
        "joints": [{"name": j, "range_rad": [round(float(v), 4) for v in m.joint(j).range]} for j in spec.joints],
        "fingers": [
            {"finger": f, "joint": j, "actuator": a, "open_rad": o, "closed_rad": c, "closing_ctrl": round(float(u), 4),
             "force_range": _force(m, a)}
            for f, j, a, o, c, u in zip(
                spec.fingers, spec.proximal_joints, spec.actuators, spec.open, spec.closed, ctrl, strict=True
            )
        ],  # fmt: skip
        "couplings": len(env.scene.couplings),
        "held": [{"joint": h.joint, "actuator": h.actuator, "value_rad": h.value, **_gains(m, h.actuator),
                  "force_range": _force(m, h.actuator)} for h in spec.held],  # fmt: skip
        "palm_site": spec.palm_site,
        "palm_site_offset_m": [round(float(v), 4) for v in palm],
        "camera": spec.camera or None,
        "touch_sites": list(spec.touch_sites),
        "expert": spec.expert_parameters,
        "slowdown": round(spec.slowdown, 4),
        "sensed_size": sensed_size(spec.n_joints, len(spec.touch_sites)),
        "observation_sizes": {s: obs_set_size(s, spec.n_joints) for s in OBS_SETS},
        "actions": {"synergy": 1, "fingers": spec.n_fingers},
        "resets_checked": resets,
        "closest_to_table_m": round(worst["table"], 4) if np.isfinite(worst["table"]) else None,
        "closest_to_object_m": round(worst["object"], 4) if np.isfinite(worst["object"]) else None,
        "self_contacts_at_reset": self_contacts,
        "closure_at_reset": round(closure_at_reset, 4),
        "warnings": hand_warnings(spec, m),
    }
    env.close()
    return report


def hand_warnings(spec: HandSpec, model: mujoco.MjModel) -> list[str]:
    """What `hand check` warns about (env/hand_lint.py): the hand file read again, and the compiled scene."""
    root = ET.parse(spec.model_file).getroot()
    resolve_files(root, spec.model_file.parent)
    declared = {*spec.joints, *(h.joint for h in spec.held)}
    return model_warnings(root, spec.model_file) + compiled_warnings(model, spec.root_body, declared)


def _force(model: mujoco.MjModel, actuator: str) -> list[float] | str:
    """An actuator's force range (N or N m), or "unlimited" where MuJoCo does not limit it."""
    act = model.actuator(actuator)
    if not bool(model.actuator_forcelimited[act.id]):
        return "unlimited"
    return [round(float(v), 3) for v in act.forcerange]


def _gains(model: mujoco.MjModel, actuator: str) -> dict[str, float]:
    """A position servo's gains as MuJoCo compiled them: kp = gain, kv = -(bias on velocity)."""
    act = model.actuator(actuator)
    return {"kp": round(float(act.gainprm[0]), 4), "kv": round(float(-act.biasprm[2]), 4) + 0.0}


def format_report(report: dict[str, Any]) -> str:
    """The report as a few readable lines."""
    lines = [f"hand {report['hand']}: {report['model']} ({report['mass_kg']} kg)",
             f"  joints ({len(report['joints'])}): " + ", ".join(j["name"] for j in report["joints"])]  # fmt: skip
    for f in report["fingers"]:
        lines.append(f"  {f['finger']:<7} {f['joint']} open {f['open_rad']:g} closed {f['closed_rad']:g} rad, "
                     f"servo {f['actuator']} ctrl {f['closing_ctrl']:g} at full close, "
                     f"force {f['force_range']}")  # fmt: skip
    held = ", ".join(f"{h['joint']} at {h['value_rad']:g} rad (servo {h['actuator']}: kp {h['kp']:g}, "
                     f"kv {h['kv']:g}, force {h['force_range']})" for h in report["held"]) or "none"  # fmt: skip
    sizes = ", ".join(f"{k} {v}" for k, v in report["observation_sizes"].items())
    lines += [
        f"  couplings {report['couplings']}, held: {held}",
        f"  palm site {report['palm_site']}, camera {report['camera'] or 'none (no O6)'}",
        f"  touch sites ({len(report['touch_sites'])}): "
        f"{', '.join(report['touch_sites']) or 'none (no obs_extra touch)'}; O6 sensed {report['sensed_size']}",
        "  expert: " + (", ".join(f"{k} {v:g}" for k, v in report["expert"].items()) + " (on top of eq. 5)"
                        if report["expert"] else f"eq. 5 retimed for a hand {report['slowdown']:g}x slower than "
                        "the paper's (d_c and K scaled)" if report["slowdown"] > 1 else "the paper's eq. 5"),
        f"  observations: {sizes}; actions: synergy 1, fingers {report['actions']['fingers']}",
        f"  {report['resets_checked']} resets: closest to the table {report['closest_to_table_m']} m, to the object "
        f"{report['closest_to_object_m']} m (None: no contact within margins), "
        f"self contacts {report['self_contacts_at_reset']}",
        f"  closure at reset {report['closure_at_reset']}",
        *(f"warning: {w}" for w in report["warnings"]),
        "ok" if not report["warnings"] else f"ok, with {len(report['warnings'])} warning(s)",
    ]  # fmt: skip
    return "\n".join(lines)
