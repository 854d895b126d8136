"""How the human's arm carries the hand: the paper's rigid weld, or a compliant arm.

`rigid` (the default, the paper's world): the scene's weld `hand_carry` ties the hand's root body to the
mocap pose the transport moves (a stiff constraint, solref 0.01 s, whose force has no limit), so the hand
goes where the recorded or modelled wrist goes, through an object in the way if need be.

`compliant`: the weld is switched off and the arm is an impedance about the moving wrist pose, with values
measured on human arms (docs/differences.md, "The compliant carry", gives the sources):

    F   = clip(K   (x_w - x) + B   (v_w - v), +-F_max) + m_hand g + (m_hand + m_arm) a_w
    tau = clip(K_r  theta    + B_r (w_w - w), +-tau_max) + (the hand's weight about its root) + I_arm alpha_w

per axis of the wrist's frame: x_w, v_w, a_w are the wrist's (the mocap body's) position, velocity and
acceleration, theta the rotation vector from the hand's orientation to the wrist's, w the angular velocities.
The impedance terms are six MuJoCo position actuators on the palm site with the wrist as reference site
(Cartesian site transmission; their damping is implicit in the integrator), their force range the limits;
the feed-forward terms (the arm holds up the hand's weight and moves itself and the hand along the wrist's
path, an internal model) are applied to the root body once per control step. The arm's own inertia is added
to the hand's free joint as armature (mass and rotational inertia without weight), so an object in the way
meets a hand with an arm behind it, not a floating 0.4 kg hand.

Needs the model and data only: nothing here knows the task.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

CARRIES: tuple[str, ...] = ("rigid", "compliant")
WRIST_SITE: str = "carry_wrist"  # the reference site on the mocap body
ARM_ACTUATORS: tuple[str, ...] = tuple(f"carry_{axis}" for axis in ("x", "y", "z", "rx", "ry", "rz"))


@dataclass(frozen=True)
class ArmImpedance:
    """The compliant arm at the hand (defaults in EnvOptions, with their sources in docs/differences.md)."""

    stiffness: float  # (N/m) translational, K
    damping: float  # (N s/m) translational, B
    mass: float  # (kg) the arm's effective mass at the hand
    rot_stiffness: float  # (N m/rad) K_r
    rot_damping: float  # (N m s/rad) B_r
    rot_inertia: float  # (kg m^2) the arm's rotational inertia at the hand
    force_limit: float  # (N) the most the arm pushes or pulls, per axis, to correct an error
    torque_limit: float  # (N m) the most it turns, per axis, to correct one


def add_arm(spec: mujoco.MjSpec, mocap_body: str, palm_site: str, arm: ArmImpedance) -> None:
    """Give scene `spec` the compliant arm's actuators: a reference site on the wrist (mocap) body and six
    position servos (x, y, z, then rotation about x, y, z, in the wrist's frame) pulling the palm site to it."""
    spec.body(mocap_body).add_site(name=WRIST_SITE, size=[0.004, 0.004, 0.004], group=5)
    for axis, name in enumerate(ARM_ACTUATORS):
        turn = axis >= 3
        actuator = spec.add_actuator(name=name, target=palm_site, trntype=mujoco.mjtTrn.mjTRN_SITE, refsite=WRIST_SITE)
        actuator.gear = np.eye(6)[axis]
        stiffness, damping = (arm.rot_stiffness, arm.rot_damping) if turn else (arm.stiffness, arm.damping)
        actuator.set_to_position(kp=stiffness, kv=damping)
        limit = arm.torque_limit if turn else arm.force_limit
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-limit, limit]


def rotation_vector(q: np.ndarray) -> np.ndarray:
    """Axis times angle (rad) of unit quaternion `q` (w, x, y, z), the short way round."""
    out = np.empty(3)
    mujoco.mju_quat2Vel(out, q if q[0] >= 0 else -q, 1.0)
    return out


class CompliantCarry:
    """The compliant arm of one environment's model, built with `add_arm` (see the module docstring).

    Args:
        model: the compiled scene; its carry weld is switched off and the hand's free joint given the arm's
            inertia as armature (this model only: each environment compiles its own).
        root_body: id of the hand's root body (one free joint at its origin, the palm site there too).
        weld: id of the carry weld.
        arm: the arm's impedance, as given to `add_arm`.
    """

    def __init__(self, model: mujoco.MjModel, root_body: int, weld: int, arm: ArmImpedance) -> None:
        self.arm = arm
        self.root = root_body
        dof = int(model.jnt_dofadr[model.body_jntadr[root_body]])
        model.eq_active0[weld] = 0
        model.dof_armature[dof : dof + 3] += arm.mass
        model.dof_armature[dof + 3 : dof + 6] += arm.rot_inertia
        scratch = mujoco.MjData(model)
        mujoco.mj_setConst(model, scratch)  # the constraints' scaling follows the new inertia
        mujoco.mj_forward(model, scratch)
        root_rot = scratch.xmat[root_body].reshape(3, 3)
        self.lever = root_rot.T @ (scratch.subtree_com[root_body] - scratch.xipos[root_body])
        """(m, root frame) from the root body's centre of mass to the hand's (fingers at their zero angles: the
        fingers move it by millimetres); fixed, so that the feed-forward depends on the state alone"""
        self.qadr = int(model.jnt_qposadr[model.body_jntadr[root_body]])
        first = model.actuator(ARM_ACTUATORS[0]).id
        self.actuators = slice(first, first + len(ARM_ACTUATORS))
        self.ratio = np.array([arm.damping] * 3 + [arm.rot_damping] * 3) / np.array(
            [arm.stiffness] * 3 + [arm.rot_stiffness] * 3
        )
        """(s) damping over stiffness: the servo's set point that makes its damping relative to the wrist's motion"""
        self.weight = -float(model.body_subtreemass[root_body]) * np.asarray(model.opt.gravity, dtype=np.float64)
        """(N) what the arm holds up: the hand's weight, reversed"""
        self.moved_mass = float(model.body_subtreemass[root_body]) + arm.mass
        """(kg) what the feed-forward accelerates: the hand and the arm's effective mass"""
        self.velocity = np.zeros(3)
        """(m/s, world) the wrist's velocity over the last control step"""
        self.angular_velocity = np.zeros(3)
        """(rad/s, world) likewise, its angular velocity"""

    def reset(self) -> None:
        """The wrist at rest (an episode's start)."""
        self.velocity = np.zeros(3)
        self.angular_velocity = np.zeros(3)

    def command(self, data: mujoco.MjData, start: tuple[np.ndarray, np.ndarray], target: tuple[np.ndarray, np.ndarray],
                duration: float) -> None:  # fmt: skip
        """Set the arm for a control step of `duration` (s) in which the wrist moves from pose `start` to `target`
        (position in m, quaternion w x y z): the servos' set points and the feed-forward force and torque."""
        (p0, q0), (p1, q1) = start, target
        v = (p1 - p0) / duration
        turn = np.empty(4)
        mujoco.mju_mulQuat(turn, q1, np.array([q0[0], -q0[1], -q0[2], -q0[3]]))
        w = rotation_vector(turn) / duration
        wrist = np.empty(9)
        mujoco.mju_quat2Mat(wrist, q1)
        to_wrist = wrist.reshape(3, 3).T  # world -> the wrist's frame, the servos' axes
        data.ctrl[self.actuators] = self.ratio * np.concatenate([to_wrist @ v, to_wrist @ w])
        push = self.moved_mass * (v - self.velocity) / duration
        twist = self.arm.rot_inertia * (w - self.angular_velocity) / duration
        self.velocity, self.angular_velocity = v, w
        # xfrc_applied acts at the root body's centre of mass; these act at the hand's (subtree) one.
        force = self.weight + push
        hand = np.empty(9)
        mujoco.mju_quat2Mat(hand, data.qpos[self.qadr + 3 : self.qadr + 7])
        data.xfrc_applied[self.root, :3] = force
        data.xfrc_applied[self.root, 3:] = twist + np.cross(hand.reshape(3, 3) @ self.lever, force)
