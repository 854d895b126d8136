"""The compiled scene of one environment, in the manner of dm_control's Physics: the MuJoCo model and data, the
indices a step reads (named, computed once), and the reads themselves (closure, contacts, what the hand senses).
The task (env/grasp_env.py) composes it; it knows nothing of rewards, reaches or observations."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from prosthetic_grasp.env import scene_constants as sc
from prosthetic_grasp.env.carry import CompliantCarry, add_arm
from prosthetic_grasp.env.finger_speed import closing_ctrl, retime_fingers
from prosthetic_grasp.env.hands import (
    CARRY_WELD,
    HandSpec,
    build_model,
    finger_actuators,
    joint_couplings,
    load_hand,
)
from prosthetic_grasp.env.model_draws import (
    PlacedObject,
    apply_actuator_strength,
    apply_appearance,
    apply_object,
)
from prosthetic_grasp.env.objects import HANDLE_GEOM, add_handle, item_named, place_item
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.env.randomization import APPEARANCE, AppearanceDefaults, ObjectDefaults
from prosthetic_grasp.env.touch import TouchSensors

PHYSICS_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
"""MuJoCo's state that continues a simulation exactly (time, qpos, qvel, act, warm start, controls, mocap)."""

DATA_VIEWS: tuple[str, ...] = ("divergence_stats", "qpos", "qvel", "ctrl", "mocap_pos", "site_xpos")
"""The scene's attributes that are views into its MjData (`bind_data`): never pickled, re-made."""


def build_scene_model(options: EnvOptions, hand: HandSpec, mug: bool) -> mujoco.MjModel:
    """The scene with `hand`, and the compliant arm and the mug's handle where `options` and the catalogue ask."""
    arm = options.arm_impedance()
    if arm is None and not mug:
        model = build_model(hand)  # (the paper's scene, compiled from its XML as it always was)
    else:

        def edit(scene: mujoco.MjSpec) -> None:
            if arm is not None:
                add_arm(scene, sc.HAND_MOCAP_BODY, hand.palm_site, arm)
            if mug:
                add_handle(scene, sc.OBJECT_BODY)

        model = build_model(hand, edit)
    if options.closing_time is not None:
        retime_fingers(model, hand, options.closing_time)
    return model


class Scene:
    """One environment's model and data with what its steps read of them.

    Args: `options` (the world: arm, finger speed), `hand`, `mug` (whether the catalogue draws a mug, whose handle
    the model then has), `touch_sites` (the sites read as touch sensors; none when no observation reads them);
    `model` and `data` to read instead of compiling new ones (an environment pickled whole by 0.3)."""

    def __init__(self, options: EnvOptions, hand: HandSpec, mug: bool = False, touch_sites: tuple[str, ...] = (),
                 model: mujoco.MjModel | None = None, data: mujoco.MjData | None = None) -> None:  # fmt: skip
        self.options, self.hand, self.mug, self.touch_sites = options, hand, mug, tuple(touch_sites)
        self.model = build_scene_model(options, hand, mug) if model is None else model
        self.data = mujoco.MjData(self.model) if data is None else data
        self.appearance_changed = False  # whether the last episode's draws changed the appearance
        self.world: dict[str, Any] | None = None  # the draws apply_world last wrote
        self._read_indices()
        self.bind_data()

    def _read_indices(self) -> None:
        m, hand = self.model, self.hand
        jnt = [m.joint(n).id for n in hand.joints]
        self.hand_body = root = m.body(hand.root_body).id
        hand_free = int(m.body_jntadr[root])  # its free joint, the only joint a free body has (hands.check_model)
        obj_free = m.joint(sc.OBJECT_FREE_JOINT).id
        self.hand_qadr = int(m.jnt_qposadr[hand_free])
        self.obj_qadr = int(m.jnt_qposadr[obj_free])
        self.pos_idx = np.concatenate(
            [m.jnt_qposadr[jnt], np.arange(7) + self.hand_qadr, np.arange(7) + self.obj_qadr]
        ).astype(np.intp)
        self.vel_idx = np.concatenate(
            [m.jnt_dofadr[jnt], np.arange(6) + m.jnt_dofadr[hand_free], np.arange(6) + m.jnt_dofadr[obj_free]]
        ).astype(np.intp)
        self.proximal_qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in hand.proximal_joints], dtype=np.intp)
        self.proximal_open = np.array(hand.open)
        self.inv_proximal_span = 1.0 / (np.array(hand.closed) - self.proximal_open)
        self.closing_speed = closing_ctrl(m, hand, self.options.closing_time)
        self.act_slice = finger_actuators(m, hand)
        self.mocap_id = int(m.body_mocapid[m.body(sc.HAND_MOCAP_BODY).id])
        self.palm_site = m.site(hand.palm_site).id
        self.object_geom = m.geom(sc.OBJECT_GEOM).id
        self.object_body = m.body(sc.OBJECT_BODY).id
        self.object_defaults = ObjectDefaults.read(m, self.object_geom, self.object_body)
        self.handle_geom = m.geom(HANDLE_GEOM).id if self.mug else -1
        self.touch = TouchSensors(m, self.touch_sites, root) if self.touch_sites else None
        self.finger_of_body: dict[int, int] = {}  # body -> finger: its driven joint's body and those beyond
        for finger, joint in enumerate(hand.proximal_joints):
            base = int(m.jnt_bodyid[m.joint(joint).id])
            for body in range(base, m.nbody):
                if body == base or self.finger_of_body.get(int(m.body_parentid[body])) == finger:
                    self.finger_of_body[body] = finger
        self.act_gain = m.actuator_gainprm[self.act_slice, 0].copy()
        self.act_force = m.actuator_forcerange[self.act_slice].copy()
        self.n_substeps = sc.N_SUBSTEPS
        impedance = self.options.arm_impedance()
        self.carry = None if impedance is None else CompliantCarry(m, root, m.equality(CARRY_WELD).id, impedance)
        self.couplings = joint_couplings(m, hand)
        self.held = [(int(m.jnt_qposadr[m.joint(h.joint).id]), m.actuator(h.actuator).id, h.value) for h in hand.held]
        self.materials = (m.material(sc.OBJECT_MATERIAL).id, m.material(sc.TABLE_MATERIAL).id)
        cameras = [m.camera(i).name for i in range(m.ncam)]  # (a 0.3 model has no palm camera)
        self.palm_camera_id = cameras.index(hand.camera) if hand.camera in cameras else -1
        self.appearance = AppearanceDefaults.read(m, *self.materials, self.palm_camera_id)
        if not math.isclose(m.opt.timestep, sc.PHYSICS_TIMESTEP):
            raise RuntimeError(f"scene timestep {m.opt.timestep} differs from {sc.PHYSICS_TIMESTEP}")

    def bind_data(self) -> None:
        """Views into self.data that each step reads (DATA_VIEWS): an MjData attribute costs a new view per read."""
        d, w = self.data, mujoco.mjtWarning
        self.divergence_stats = [d.warning[k] for k in (w.mjWARN_BADQPOS, w.mjWARN_BADQVEL, w.mjWARN_BADQACC)]
        self.qpos, self.qvel, self.ctrl = d.qpos, d.qvel, d.ctrl
        self.mocap_pos, self.site_xpos = d.mocap_pos, d.site_xpos

    # ----------------------------------------------------------------------------------------------
    def apply_world(self, world: dict[str, Any]) -> PlacedObject:
        """Write an episode's draws (object, actuator strength, appearance) into the model."""
        m, self.world = self.model, world
        if world.get("object"):
            placed = place_item(m, self.object_geom, self.object_body, self.handle_geom, self.object_defaults,
                                item_named(world["object"], self.options.objects), world["object_turn"])  # fmt: skip
        else:
            placed = apply_object(m, self.object_geom, self.object_body, self.object_defaults, world)
        apply_actuator_strength(m, self.act_slice, self.act_gain, self.act_force, world["actuator_strength"])
        varied = any(world[name] is not None for name in APPEARANCE)
        if varied or self.appearance_changed:  # (restored once after a varied episode, then left alone)
            apply_appearance(m, *self.materials, self.palm_camera_id, self.appearance, world)
            self.appearance_changed = varied
        return placed

    def place(self, hand_position: np.ndarray, hand_quat: np.ndarray, object_height: float, object_quat: np.ndarray,
              closure: float) -> None:  # fmt: skip
        """An episode's start (after mj_resetData): the hand and the wrist at their pose, the object at rest at the
        origin, `object_height` (m) up, the fingers at `closure`; the arm at rest."""
        d, hand, obj = self.data, self.hand_qadr, self.obj_qadr
        d.qpos[hand : hand + 3] = hand_position
        d.qpos[hand + 3 : hand + 7] = hand_quat
        d.mocap_pos[self.mocap_id] = hand_position
        d.mocap_quat[self.mocap_id] = hand_quat
        d.qpos[obj : obj + 3] = (0.0, 0.0, object_height)
        d.qpos[obj + 3 : obj + 7] = object_quat
        self.set_hand_closure(closure)
        if self.carry is not None:
            self.carry.reset()
        mujoco.mj_forward(self.model, d)

    def set_hand_closure(self, closure: float) -> None:
        """Proximal joints at `closure`, coupled joints where their couplings put them, held joints held."""
        q, ctrl = self.data.qpos, self.data.ctrl
        q[self.proximal_qadr] = self.proximal_open + closure / self.inv_proximal_span
        for target, source, poly, inverse in self.couplings:
            x = q[source]
            if inverse:
                q[target] = (x - poly[0]) / poly[1]
            else:
                q[target] = poly[0] + x * (poly[1] + x * (poly[2] + x * (poly[3] + x * poly[4])))
        for qadr, actuator, value in self.held:
            q[qadr] = value
            ctrl[actuator] = value

    # ----------------------------------------------------------------------------------------------
    # Physics reads.
    def r_rel(self) -> np.ndarray:
        """Object position minus palm centre (m)."""
        return self.qpos[self.obj_qadr : self.obj_qadr + 3] - self.site_xpos[self.palm_site]

    def closure(self) -> float:
        """Hand closure h: the largest normalized flexion of the five proximal joints (0 open, 1 closed)."""
        flex = (self.qpos[self.proximal_qadr] - self.proximal_open) * self.inv_proximal_span
        return max(flex.tolist())  # Python's max beats ndarray.max on five values

    def object_height(self) -> float:
        """The object's centre of mass above the world's floor (m), as a Python float (cheaper to compare)."""
        return self.qpos.item(self.obj_qadr + 2)

    def table_force(self) -> float:
        """The sum of the normal forces between the hand and the table now (N): how hard the hand presses on it."""
        m, d = self.model, self.data
        table, force, total = m.geom("table").id, np.zeros(6), 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            other = c.geom2 if c.geom1 == table else c.geom1 if c.geom2 == table else -1
            if other >= 0 and m.body_rootid[m.geom_bodyid[other]] == self.hand_body:
                mujoco.mj_contactForce(m, d, i, force)
                total += force[0]
        return total

    def object_contacts(self) -> list[tuple[int, int]]:
        """(contact index, hand body) of each contact between the hand and the object now."""
        m, d, found = self.model, self.data, []
        for i in range(d.ncon):
            g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
            if self.object_geom in (g1, g2):
                body = int(m.geom_bodyid[g2 if g1 == self.object_geom else g1])
                if m.body_rootid[body] == self.hand_body:
                    found.append((i, body))
        return found

    def sensed(self, closure: float, touch: np.ndarray) -> np.ndarray:
        """What the hand itself measures (O6's "sensed", observations.SENSED_SIZES): joint angles and velocities,
        the hand's velocity, angular velocity and gravity in its own frame, `closure`, the `touch` reading."""
        m, d = self.model, self.data
        joints = self.hand.n_joints
        velocity = np.empty(6)  # angular then linear, in the hand's frame
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, self.hand_body, velocity, 1)
        gravity = -d.xmat[self.hand_body][6:9]  # world -z in the hand's frame: minus the third row of R
        return np.concatenate([d.qpos[self.pos_idx[:joints]], d.qvel[self.vel_idx[:joints]], velocity[3:],
                               velocity[:3], gravity, [closure], touch])  # fmt: skip

    def divergence_warnings(self) -> int:
        bad_qpos, bad_qvel, bad_qacc = self.divergence_stats
        return bad_qpos.number + bad_qvel.number + bad_qacc.number

    # ----------------------------------------------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        """What rebuilds this scene as it is: how it was made, the episode's draws it holds and MuJoCo's state;
        not the compiled model and its data."""
        physics = np.empty(mujoco.mj_stateSize(self.model, PHYSICS_STATE))
        mujoco.mj_getState(self.model, self.data, physics, PHYSICS_STATE)
        carry = None if self.carry is None else (self.carry.velocity, self.carry.angular_velocity)
        gain = None if self.touch is None else self.touch.gain
        return {"options": self.options, "mug": self.mug, "touch_sites": self.touch_sites, "physics": physics,
                "world": self.world, "carry": carry, "touch_gain": gain}  # fmt: skip

    def __setstate__(self, state: dict[str, Any]) -> None:
        options = state["options"]
        self.__dict__.update(Scene(options, load_hand(options.hand), state["mug"], state["touch_sites"]).__dict__)
        self.restore(state["world"], state["physics"], state["carry"], state["touch_gain"])

    def restore(self, world: dict[str, Any] | None, physics: np.ndarray, carry: tuple | None = None,
                touch_gain: np.ndarray | None = None) -> None:  # fmt: skip
        """Put back an episode: its draws into the model, the arm's velocity, the touch parts, MuJoCo's state."""
        if world is not None:
            self.apply_world(world)
        if carry is not None and self.carry is not None:
            self.carry.velocity, self.carry.angular_velocity = carry
        if touch_gain is not None and self.touch is not None:
            self.touch.gain = touch_gain
        mujoco.mj_setState(self.model, self.data, physics, PHYSICS_STATE)
        mujoco.mj_forward(self.model, self.data)
