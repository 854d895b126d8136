"""Finger speed as an option: a hand that closes open -> closed in `closing_time` seconds at full command.

A commercial hand's closing time is a property of its drive (motor and gearing), not of its grip. So a faster or
slower hand here is the same hand with its drive retimed: each finger servo's speed at full command is the stroke
over `closing_time`. For a faster hand the finger joints' damping (the drive's viscous loss in the model) is
scaled by s = closing_time / full_stroke_time and their armature (the drive's inertia) by s^2: the declared
drive, played faster, with the same share of the servos' force at full speed. A slower hand keeps its digits and
is only commanded slower. The servos' force limits, and so the grip, are unchanged; what can still stop a servo
is the digits' own inertia, checked by simulating the hand in free air (`closing_time_check`).
"""

from __future__ import annotations

import math
from functools import cache

import mujoco
import numpy as np

from prosthetic_grasp.env.hands import HandSpec, build_model, finger_actuators, load_hand

MEASURED_FRACTION: float = 0.4
"""The speed is measured over the first 40 % of each digit's stroke, from rest: further on, a hand's own digits
may meet (the authors' hand stops at 47-94 % of its stroke in free air)."""
TOLERANCE: float = 1.25
"""A closing time is reachable when the simulated digits keep within this factor of it (the hand as declared
is at 1.06x of its full_stroke_time: its velocity servos lag their command)."""
SLOWEST: float = 10.0
"""(s) the slowest closing time the option takes."""


class ClosingTimeError(ValueError):
    """A closing time the hand's servos cannot reach, naming what they can."""


def closing_ctrl(model: mujoco.MjModel, spec: HandSpec, closing_time: float | None) -> np.ndarray:
    """Each finger servo's control at full closing command for `closing_time` (s; None: the hand's own
    `full_stroke_time`), divided by the actuator's gear as in `HandSpec.closing_ctrl`."""
    if closing_time is None:
        return spec.closing_ctrl(model)
    gear = np.array([model.actuator(a).gear[0] for a in spec.actuators])
    return (np.array(spec.closed) - np.array(spec.open)) / closing_time / gear


def retime_fingers(model: mujoco.MjModel, spec: HandSpec, closing_time: float) -> None:
    """Retime `model`'s finger drives in place for `closing_time` (s): for a faster hand, the finger joints'
    damping scaled by s = closing_time / full_stroke_time and their armature (the drive's inertia) by s^2, so
    the drive is the declared one in a faster time; each servo's control range widened to its speed."""
    scale = min(1.0, closing_time / spec.full_stroke_time)  # a slower drive: the same digits, commanded slower
    held = {h.joint for h in spec.held}
    for name in spec.joints:
        if name not in held:
            dof = model.jnt_dofadr[model.joint(name).id]
            model.dof_damping[dof] *= scale
            model.dof_armature[dof] *= scale**2
    for actuator, ctrl in zip(spec.actuators, closing_ctrl(model, spec, closing_time)):
        i = model.actuator(actuator).id
        low, high = model.actuator_ctrlrange[i]
        model.actuator_ctrlrange[i] = (min(low, -abs(ctrl)), max(high, abs(ctrl)))


@cache
def simulated_closing_time(hand: str, closing_time: float | None) -> float:
    """(s) the closing time the hand `hand` shows in free air at full closing command, from rest: the time its
    slowest digit takes to the `MEASURED_FRACTION` of its stroke, over that fraction; `closing_time` None: the
    hand as declared."""
    spec = load_hand(hand)
    model = build_model(spec)
    if closing_time is not None:
        retime_fingers(model, spec, closing_time)
    speed = closing_ctrl(model, spec, closing_time)
    model.opt.gravity[:] = 0.0  # the stroke itself, whichever way the hand faces
    data = mujoco.MjData(model)
    qadr = np.array([model.jnt_qposadr[model.joint(j).id] for j in spec.proximal_joints])
    data.qpos[qadr] = spec.open
    for h in spec.held:
        data.qpos[model.jnt_qposadr[model.joint(h.joint).id]] = h.value
        data.ctrl[model.actuator(h.actuator).id] = h.value
    data.ctrl[finger_actuators(model, spec)] = speed
    mujoco.mj_forward(model, data)
    opened, stroke = np.array(spec.open), np.array(spec.closed) - np.array(spec.open)
    limit = 3.0 * (closing_time or spec.full_stroke_time)
    while data.time < limit:
        mujoco.mj_step(model, data)
        if np.all((data.qpos[qadr] - opened) / stroke >= MEASURED_FRACTION):
            return float(data.time) / MEASURED_FRACTION
    return float("inf")


def closing_time_check(hand: str, closing_time: float) -> None:
    """ClosingTimeError when the servos of `hand` cannot close it in `closing_time` (s), naming the fastest
    closing time they reach."""
    took = simulated_closing_time(hand, closing_time)
    if took <= TOLERANCE * closing_time:
        return
    spec = load_hand(hand)
    model = build_model(spec)
    forces = [float(model.actuator_forcerange[model.actuator(a).id][1]) for a in spec.actuators]
    gears = [float(model.actuator(a).gear[0]) for a in spec.actuators]
    low, high = closing_time, spec.full_stroke_time  # the hand's own speed is reachable, by its declaration
    for _ in range(12):  # the fastest reachable closing time, to 0.1 %
        middle = (low + high) / 2
        low, high = (low, middle) if simulated_closing_time(hand, middle) <= TOLERANCE * middle else (middle, high)
    force = f"{min(forces):g}" if min(forces) == max(forces) else f"{min(forces):g}-{max(forces):g}"
    pace = (f"close at the pace of {took:.2f} s" if math.isfinite(took)
            else f"do not get through {MEASURED_FRACTION:.0%} of their stroke in {3 * closing_time:g} s")  # fmt: skip
    raise ClosingTimeError(
        f"closing_time={closing_time:g} s is beyond hand {spec.name!r}: its finger servos (force limit {force}, "
        f"gear {', '.join(f'{g:g}' for g in sorted(set(gears)))}) against the digits' inertia {pace} at that "
        f"command; choose closing_time >= {high:.2f} s, or give the hand stronger servos (forcerange in its model)"
    )
