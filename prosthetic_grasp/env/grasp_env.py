"""ProstheticGrasp-v0: a prosthetic hand carried by a human reach grasps and lifts a cylinder."""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from prosthetic_grasp.env import scene_constants as sc
from prosthetic_grasp.env.carry import CompliantCarry, add_arm
from prosthetic_grasp.env.finger_speed import closing_ctrl, retime_fingers
from prosthetic_grasp.env.hands import CARRY_WELD, HandSpec, build_model, joint_couplings, load_hand
from prosthetic_grasp.env.human_reaches import HumanReach
from prosthetic_grasp.env.objects import CATALOGUE, HANDLE_GEOM, CatalogueItem, add_handle, place_item
from prosthetic_grasp.env.observations import (
    ELEMENT_BOUNDS,
    OBS_SETS,
    PIXEL_OBS_SETS,
    SENSED_BOUND,
    StepReading,
    element_sizes,
    obs_set_layout,
    sensed_size,
    state_vector,
)
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.env.palm_camera import PalmCamera
from prosthetic_grasp.env.randomization import (
    APPEARANCE,
    AppearanceDefaults,
    ObjectDefaults,
    PlacedObject,
    apply_actuator_strength,
    apply_appearance,
    apply_object,
    option_streams,
)
from prosthetic_grasp.env.reach_replay import HumanReachTransport, yaw_quat
from prosthetic_grasp.env.rendering import make_renderer, missing_backend
from prosthetic_grasp.env.touch import TouchSensors
from prosthetic_grasp.env.transport import (
    DELTA_FRACTION,
    MinimumJerkTransport,
    PathTransport,
    Transport,
    rollout_positions,
    tremor_offsets,
    warp_piece,
)
from prosthetic_grasp.env.user_model import SETTLE_CLOSURE, SETTLE_TIME, UserReplay

MIN_GRASP_HEIGHT: float = 0.05  # (m) palm centre at the grasp point, at least (palm half height 0.045 m).
RENDER_MODES: tuple[str, ...] = ("rgb_array",)
_UPRIGHT: np.ndarray = np.array([1.0, 0.0, 0.0, 0.0])  # the identity quaternion: an object resting unturned


PHYSICS_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
"""MuJoCo's state that continues a simulation exactly (time, qpos, qvel, act, warm start, controls, mocap)."""

DATA_VIEWS: tuple[str, ...] = ("_divergence_stats", "_qpos", "_qvel", "_ctrl", "_mocap_pos", "_site_xpos")
"""The environment's attributes that are views into its MjData (`_bind_data`): never pickled, re-made."""


Observation = np.ndarray | dict[str, np.ndarray]
"""A state set's vector, or O6's {"image": ..., "sensed": ...}."""


class PhysicsDivergenceError(RuntimeError):
    """MuJoCo reported an unstable simulation or the state became non-finite."""


class ProstheticGraspEnv(gym.Env):
    """A five-finger prosthetic hand, carried by a simulated human reach, grasps a cylinder.

    ## Description
    The hand of the paper "Towards End-to-End Control of a Robot Prosthetic Hand via Reinforcement
    Learning" (Sharif et al.). A human (the Hoff-Arbib minimum-jerk transport model) carries the hand
    from a random start to a grasp point beside a cylinder in 3 s, then lifts it 20 cm in 2 s. The agent
    controls only the fingers and must open them in time to pass around the cylinder, then close them
    so the cylinder is lifted with the hand.

    ## Action Space
    `action_mode="synergy"` (default): `Box(-1, 1, (1,))`, one normalized closing velocity sent to all
    five digits (1 closes each digit over its whole range in 1.57 s, -1 opens). `action_mode="fingers"`:
    `Box(-1, 1, (5,))`, one such command per digit (index, middle, ring, little, thumb). Finite values
    outside [-1, 1] are clipped; NaN, infinite or wrongly shaped actions raise ValueError.

    ## Observation Space
    `Box(low, high, (n,))`, float64, with wide finite bounds and n set by `obs_set` (paper Table III):
    O0 52 (position 25, velocity 23, r_rel 3, |r_rel| 1), O1 49 (position, velocity, |r_rel,xy|),
    O2 26 (position, closure), O3 4 (r_rel, closure), O4 5 (r_rel, |r_rel|, closure),
    O5 2 (closure, normalized distance). O6 is a `Dict`: "image", the palm camera's uint8
    (image_size, image_size, 3 | 1 | 4) for image_channels rgb | depth | rgbd, and "sensed" (38,), what the
    hand itself measures: 11 joint angles, 11 joint velocities, the hand's linear and angular velocity and
    the gravity direction in its own frame (an IMU), closure, and a pressure reading at each of its six touch
    sites (32 values for a hand that declares none); no object pose, no distance. position = 11 hand
    joint angles, hand position and quaternion, object position and quaternion; velocity = 11 joint
    velocities, hand linear and angular velocity, object linear and angular velocity; r_rel = object
    minus palm centre (m); closure h in [0, 1] is the largest normalized flexion of the proximal joints.
    Beyond the paper, `obs_extra` appends elements to a state set (object_size: the object's extent from its
    centre towards the hand and its height, m) and `obs_history` K stacks K frames of it, newest first (K
    times the size).

    ## Rewards
    Sparse: 1 at each step where the object's centre of mass is at least `lift_threshold` (12.5 cm)
    above its resting height, else 0. The largest return of an episode is 43.

    ## Starting State
    The palm centre starts `r` ~ U(`start_radius`) = U(0.20, 0.45) m from the object along the approach
    direction at polar angle theta ~ U(`start_angle`) = U(pi/14, pi/7), 0.10 m above the table, palm
    facing the object; the grasp point's height is ~ U(`grasp_height`) = U(0.08, 0.12) m. The fingers
    start half closed. All randomness comes from `reset(seed=...)`.

    With `transport="human"` a reset instead draws one of the recorded human reaches (`reaches`: None for
    the 512 shipped with the package, or a directory of recordings; `subjects`, `start_styles` and
    `reach_ids` restrict the draw), stretches it `time_stretch` times in time, and replays it, orientation
    included, so that the palm centre passes through the grasp point at the recording's `reached` phase
    with its final approach along the palm normal (heading from `start_angle` as above); the grasp point
    is shifted by U(-`plane_offset`, `plane_offset`) in x and y (`info["world"]["grasp_point_offset"]`, m). See
    `env/reach_replay.py`.

    `randomization` (a `DomainRandomization` or a dict of option -> (low, high)) varies the world at each
    reset: object size, mass, friction and shape; the reach's duration, speed profile, sideways start
    offset and tremor; observation noise and delay; actuator strength. All off by default (the paper's
    world); see `env/randomization.py`. With observation noise or delay, the observation and the sensed
    values in info (closure, distance, normalized_distance) are noisy and late alike; object_height,
    lifted and is_success stay true. `info["world"]` at reset holds the draw.

    `objects` ("ycb" and/or item names; env/objects.py) replaces the cylinder by an item of the catalogue drawn
    at each reset (cans, boxes, bottles, a mug, fruit, balls at their published sizes and masses; boxes and mugs
    at any yaw); `info["world"]["object"]` names it. `carry="compliant"` (env/carry.py) carries the hand through
    a human arm's stiffness, damping and force limits about the wrist pose instead of the paper's rigid weld.

    ## Episode End
    Terminated when the object's centre of mass drops `drop_tolerance` (0.5 cm) below rest (it was
    knocked over). Truncated after 251 control steps (50 Hz), when the lift has ended; with human reaches,
    when the stretched recording and a 0.4 s hold have ended (`episode_steps`, at most `max_episode_steps`).
    `info["is_success"]` is true when the episode earned reward and the object is still lifted.

    ## Hands
    `hand` (an option) chooses the hand: "ours" (the default, the project's HAPTIX-layout hand), "authors" (the
    paper authors' model and meshes) or a path to a hand declaration (env/hands.py, docs/hands.md). The
    sizes above are those of the paper's 11-joint hands; with another hand, position and velocity hold its
    joints, the per-finger action one command per finger, and "sensed" twice its joints plus 10.

    ## Arguments
    `options`, an `EnvOptions` (env/options.py: each setting with its default, unit and allowed values),
    and any of its fields as keywords on top (`gym.make("ProstheticGrasp-v0", obs_set="O1")`; lists are
    accepted for subjects, start_styles and reach_ids, a dict or `DomainRandomization` for randomization);
    render_mode ("rgb_array" or None), width and height of rendered frames (px), camera (a camera name in
    the scene).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": round(1.0 / sc.CONTROL_TIMESTEP)}
    action_space: spaces.Box
    observation_space: spaces.Box | spaces.Dict

    def __init__(
        self,
        options: EnvOptions | None = None,
        *,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        camera: str = "overview",
        **settings: Any,
    ) -> None:
        """Args: `options` (EnvOptions; default the paper's world) with `settings` (option names) on top;
        `width`, `height` (px) and `camera` of rendered frames."""
        self.options = options = (options or EnvOptions()).replace(**settings)
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"unknown render_mode {render_mode!r}; choose one of {', '.join(RENDER_MODES)} or None")
        self.pixels = options.obs_set in PIXEL_OBS_SETS
        self.obs_elements = () if self.pixels else (*OBS_SETS[options.obs_set], *options.extra_elements())
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"width and height must be > 0, got {width}x{height}")
        self.camera = camera
        self.reaches: tuple[HumanReach, ...] = options.human_reaches()
        self.current_reach: HumanReach | None = None
        self.randomization = randomization = options.domain_randomization()
        self._streams = option_streams(None)
        self.world: dict[str, Any] = randomization.sample(self._streams)
        self._rest_height = sc.OBJECT_REST_HEIGHT
        self._sensed: deque | None = None
        self._object_size = (sc.OBJECT_RADIUS, 2 * sc.OBJECT_HALF_HEIGHT)  # (m) until a reset places one
        # obs_history: the frames a state observation stacks, the newest last (cleared at reset)
        span = (options.obs_history - 1) * options.obs_history_step + 1
        self._history: deque | None = deque(maxlen=span) if options.obs_history > 1 else None

        self.hand: HandSpec = load_hand(options.hand)
        # Touch sensors where an observation reads them: obs_extra touch, or O6 with a hand that declares them.
        wants_touch = "touch" in options.extra_elements() or self.pixels
        self._touch_sites: tuple[str, ...] = self.hand.touch_sites if wants_touch else ()
        self._sizes = element_sizes(self.hand.n_joints, len(self._touch_sites))
        self._touch: TouchSensors | None = None
        self._touch_reading = np.zeros(len(self._touch_sites))
        self._recent_closure: deque = deque(maxlen=round(SETTLE_TIME / sc.CONTROL_TIMESTEP) + 1)
        self._catalogue: tuple[CatalogueItem, ...] = options.object_draw()  # (repeated by weight)
        self.model = self._build_model()
        self.data = mujoco.MjData(self.model)
        cameras = [self.model.camera(i).name for i in range(self.model.ncam)]
        if camera not in cameras:
            raise ValueError(f"unknown camera {camera!r}; the scene has {', '.join(cameras)}")
        self._renderer: mujoco.Renderer | None = None
        self._read_model_indices()

        self._piece_durations = self._pieces(self.options.transport_duration)
        longest = max([self.options.transport_duration, *(randomization.transport_duration or ())])
        self.max_episode_steps = round(sum(self._pieces(longest)) / sc.CONTROL_TIMESTEP) + 1
        if self.reaches:
            longest = max(self.reaches, key=lambda r: r.duration)
            self.max_episode_steps = self._user_path(self._replay(longest, np.zeros(3), 0.0)).n_steps
        self.episode_steps = self.max_episode_steps

        n_act = options.n_actions()
        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), dtype=np.float32)
        self._layouts: dict[str, list[tuple[str, int, int]]] = {}
        self.palm_camera: PalmCamera | None = None
        if self.pixels:
            problem = missing_backend()
            if problem:
                raise ValueError(f"obs_set={options.obs_set} renders the palm camera: {problem}")
            if not self.hand.camera:
                raise ValueError(f"obs_set={options.obs_set} needs a palm camera; hand {self.hand.name!r} has none")
            self.palm_camera = PalmCamera(self.model, self.hand.camera, options.image_size, options.image_channels)
            n_sensed = sensed_size(self.hand.n_joints, len(self._touch_sites))
            self.observation_space = spaces.Dict({
                "image": spaces.Box(0, 255, self.palm_camera.shape, dtype=np.uint8),
                "sensed": spaces.Box(-SENSED_BOUND, SENSED_BOUND, (n_sensed,), dtype=np.float64),
            })  # fmt: skip
        else:
            self._layout = obs_set_layout(options.obs_set, self.hand.n_joints, options.extra_elements(),
                                          len(self._touch_sites))  # fmt: skip
            low = np.concatenate([np.full(self._sizes[e], ELEMENT_BOUNDS[e][0]) for e in self.obs_elements])
            high = np.concatenate([np.full(self._sizes[e], ELEMENT_BOUNDS[e][1]) for e in self.obs_elements])
            frames = options.obs_history
            self.observation_space = spaces.Box(np.tile(low, frames), np.tile(high, frames), dtype=np.float64)

        self.transport: Transport | None = None
        self._steps = 0
        self._episode_return = 0.0
        self._initial_distance_xy = 1.0

    def _build_model(self) -> mujoco.MjModel:
        """The scene with this environment's hand, and the compliant arm and mug handle if its options ask."""
        arm = self.options.arm_impedance()
        mug = any(item.shape == "mug" for item in self._catalogue)
        if arm is None and not mug:
            model = build_model(self.hand)  # (the paper's scene, compiled from its XML as it always was)
        else:

            def edit(scene: mujoco.MjSpec) -> None:
                if arm is not None:
                    add_arm(scene, sc.HAND_MOCAP_BODY, self.hand.palm_site, arm)
                if mug:
                    add_handle(scene, sc.OBJECT_BODY)

            model = build_model(self.hand, edit)
        if self.options.closing_time is not None:
            retime_fingers(model, self.hand, self.options.closing_time)
        return model

    # ----------------------------------------------------------------------------------------------
    # Model reads: named, computed once.
    def _read_model_indices(self) -> None:
        m, hand = self.model, self.hand
        jnt = [m.joint(n).id for n in hand.joints]
        self._hand_body = root = m.body(hand.root_body).id
        hand_free = int(m.body_jntadr[root])  # its free joint, the only joint a free body has (hands.check_model)
        obj_free = m.joint(sc.OBJECT_FREE_JOINT).id
        self._hand_qadr = int(m.jnt_qposadr[hand_free])
        self._obj_qadr = int(m.jnt_qposadr[obj_free])
        self._pos_idx = np.concatenate(
            [m.jnt_qposadr[jnt], np.arange(7) + self._hand_qadr, np.arange(7) + self._obj_qadr]
        ).astype(np.intp)
        self._vel_idx = np.concatenate(
            [m.jnt_dofadr[jnt], np.arange(6) + m.jnt_dofadr[hand_free], np.arange(6) + m.jnt_dofadr[obj_free]]
        ).astype(np.intp)
        self._hand_dofadr = int(m.jnt_dofadr[hand_free])
        self._proximal_qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in hand.proximal_joints], dtype=np.intp)
        self._proximal_open = np.array(hand.open)
        self._inv_proximal_span = 1.0 / (np.array(hand.closed) - self._proximal_open)
        self._closing_speed = closing_ctrl(m, hand, self.options.closing_time)
        first = m.actuator(hand.actuators[0]).id
        self._act_slice = slice(first, first + hand.n_fingers)
        self._mocap_id = int(m.body_mocapid[m.body(sc.HAND_MOCAP_BODY).id])
        self._palm_site = m.site(hand.palm_site).id
        self._object_geom = m.geom(sc.OBJECT_GEOM).id
        self._object_body = m.body(sc.OBJECT_BODY).id
        self._object_defaults = ObjectDefaults.read(m, self._object_geom, self._object_body)
        self._handle_geom = m.geom(HANDLE_GEOM).id if any(i.shape == "mug" for i in self._catalogue) else -1
        self._read_hand_indices()
        self._touch = TouchSensors(m, self._touch_sites, root) if self._touch_sites else None
        self._finger_of_body: dict[int, int] = {}  # body -> finger: its driven joint's body and those beyond
        for finger, joint in enumerate(hand.proximal_joints):
            base = int(m.jnt_bodyid[m.joint(joint).id])
            for body in range(base, m.nbody):
                if body == base or self._finger_of_body.get(int(m.body_parentid[body])) == finger:
                    self._finger_of_body[body] = finger
        self._act_gain = m.actuator_gainprm[self._act_slice, 0].copy()
        self._act_force = m.actuator_forcerange[self._act_slice].copy()
        self._n_substeps = sc.N_SUBSTEPS
        impedance = self.options.arm_impedance()
        self._carry = None if impedance is None else CompliantCarry(m, root, m.equality(CARRY_WELD).id, impedance)
        self._bind_data()
        if not math.isclose(m.opt.timestep, sc.PHYSICS_TIMESTEP):
            raise RuntimeError(f"scene timestep {m.opt.timestep} differs from {sc.PHYSICS_TIMESTEP}")

    def _read_hand_indices(self) -> None:
        """What 0.4 added to the model reads (hand couplings and held joints, appearance): also filled in for
        a 0.3 pickle, whose own model and data it reads."""
        m, hand = self.model, self.hand
        self._couplings = joint_couplings(m, hand)
        self._held = [(int(m.jnt_qposadr[m.joint(h.joint).id]), m.actuator(h.actuator).id, h.value) for h in hand.held]
        self._materials = (m.material(sc.OBJECT_MATERIAL).id, m.material(sc.TABLE_MATERIAL).id)
        cameras = [m.camera(i).name for i in range(m.ncam)]  # (a 0.3 model has no palm camera)
        self._palm_camera_id = cameras.index(hand.camera) if hand.camera in cameras else -1
        self._appearance = AppearanceDefaults.read(m, *self._materials, self._palm_camera_id)
        self._appearance_changed = False

    # ----------------------------------------------------------------------------------------------
    def step(self, action: np.ndarray) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Apply one finger command for one control step (10 physics steps)."""
        if self.transport is None:
            raise RuntimeError("call reset() before step()")
        command = self._validate_action(action)
        d = self.data
        self._ctrl[self._act_slice] = command * self._closing_speed
        warnings_before = self._divergence_warnings()
        carry = self._carry
        if carry is None:
            self._move_wrist(command)
            mujoco.mj_step(self.model, d, nstep=self._n_substeps)
        else:  # the compliant arm pulls the hand towards the wrist pose as it moves
            mocap = self._mocap_id
            start = (d.mocap_pos[mocap].copy(), d.mocap_quat[mocap].copy())
            self._move_wrist(command)
            carry.command(d, start, (d.mocap_pos[mocap], d.mocap_quat[mocap]), sc.CONTROL_TIMESTEP)
            mujoco.mj_step(self.model, d, nstep=self._n_substeps)
        if self._divergence_warnings() != warnings_before:
            raise PhysicsDivergenceError(
                "MuJoCo found NaN, infinite or huge positions, velocities or accelerations in control step"
                f" {self._steps + 1} (t={self._steps * sc.CONTROL_TIMESTEP:.2f} s)"
                " and reset the simulation; this episode cannot continue"
            )
        self._steps += 1

        lift = self._qpos.item(self._obj_qadr + 2) - self._rest_height  # (a Python float: cheaper to compare)
        if not math.isfinite(lift):
            raise PhysicsDivergenceError(f"non-finite object state at t={d.time:.3f} s")
        reward = self._reward(lift)
        self._episode_return += reward
        terminated = bool(lift < -self.options.drop_tolerance)
        user_done = isinstance(self.transport, UserReplay) and self.transport.finished  # the recording played out
        ended = self._steps >= self.episode_steps or user_done
        truncated = bool(ended and not terminated)
        obs, info = self._observe(lift)
        return obs, reward, terminated, truncated, info

    def _move_wrist(self, command: np.ndarray) -> None:
        """The human's wrist (the mocap body) to the transport's next pose (`command`: the fingers' this step)."""
        assert self.transport is not None
        if isinstance(self.transport, UserReplay):  # the user watches the hand before moving on
            self._recent_closure.append(self.closure())
            self.transport.see(self.holds_object(closing=bool(np.mean(command) > 0)))
        self._mocap_pos[self._mocap_id] = self.transport.step()
        if self.reaches and isinstance(self.transport, PathTransport | UserReplay):  # a recorded reach turns the hand
            self.data.mocap_quat[self._mocap_id] = self.transport.quat

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Sample a new reach and put the hand, half closed, at its start."""
        super().reset(seed=seed)
        m, d = self.model, self.data
        if seed is not None:
            self._streams = option_streams(seed)
        world = self.world = self.randomization.sample(self._streams)
        if self._catalogue:  # one item of daily life, and its yaw relative to the approach if it has a front
            rng = self._streams["objects"]
            item = self._catalogue[int(rng.integers(len(self._catalogue)))]
            world["object"], world["object_turn"] = item.name, float(rng.uniform(0, 2 * math.pi)) if item.turns else 0.0
        placed = self._apply_world(world)
        self._rest_height = placed.rest_height
        self._object_size = (placed.radius, placed.height)
        if self.options.object_size_error:  # an estimate's error, the same all episode (within 3 sd)
            sd = self.options.object_size_error
            error = np.clip(self._streams["object_size_error"].normal(0.0, sd, 2), -3 * sd, 3 * sd)
            self._object_size = (placed.radius * (1 + error[0]), placed.height * (1 + error[1]))
        mujoco.mj_resetData(m, d)
        start, grasp, yaw = self._sample_reach(
            placed.radius - sc.OBJECT_RADIUS, world["lateral_offset"] or 0.0, placed.height
        )
        # Symmetric about its axis except a box, which is turned to face the hand (identity for the paper). An
        # item with a front: x along the approach, then turned by its draw; one without rests unturned, as the
        # paper's cylinder does, so its pose and spin in the observation do not depend on the approach.
        if world.get("object"):
            facing = yaw_quat(yaw + world["object_turn"]) if CATALOGUE[world["object"]].turns else _UPRIGHT
        else:
            facing = yaw_quat(yaw) if world["object_shapes"] == "box" else _UPRIGHT
        start, quat = self._make_transport(world, start, grasp, yaw)
        d.qpos[self._hand_qadr : self._hand_qadr + 3] = start
        d.qpos[self._hand_qadr + 3 : self._hand_qadr + 7] = quat
        d.mocap_pos[self._mocap_id] = start
        d.mocap_quat[self._mocap_id] = quat
        d.qpos[self._obj_qadr : self._obj_qadr + 3] = (0.0, 0.0, self._rest_height)
        d.qpos[self._obj_qadr + 3 : self._obj_qadr + 7] = facing
        self._set_hand_closure(self.hand.initial_closure)
        if self._carry is not None:
            self._carry.reset()
        mujoco.mj_forward(m, d)
        self._steps = 0
        self._episode_return = 0.0
        self._initial_distance_xy = float(np.linalg.norm(self._r_rel()[:2]))
        noisy = world["obs_noise"] is not None or world["obs_delay"] is not None
        self._sensed = deque(maxlen=(world["obs_delay"] or 0) + 1) if noisy else None
        if self._history is not None:
            self._history.clear()
        if self._touch is not None:
            self._touch.new_parts(self._streams["touch"])
        self._recent_closure.clear()
        obs, info = self._observe(d.qpos[self._obj_qadr + 2] - self._rest_height)
        info["world"] = {k: v for k, v in world.items() if v is not None}
        return obs, info

    def _apply_world(self, world: dict[str, Any]) -> PlacedObject:
        """Write an episode's draws (object, actuator strength) into the model."""
        m = self.model
        if world.get("object"):
            placed = place_item(m, self._object_geom, self._object_body, self._handle_geom, self._object_defaults,
                                CATALOGUE[world["object"]], world["object_turn"])  # fmt: skip
        else:
            placed = apply_object(m, self._object_geom, self._object_body, self._object_defaults, world)
        apply_actuator_strength(m, self._act_slice, self._act_gain, self._act_force, world["actuator_strength"])
        varied = any(world[name] is not None for name in APPEARANCE)
        if varied or self._appearance_changed:  # (restored once after a varied episode, then left alone)
            apply_appearance(m, *self._materials, self._palm_camera_id, self._appearance, world)
            self._appearance_changed = varied
        return placed

    def _make_transport(
        self, world: dict[str, Any], start: np.ndarray, grasp: np.ndarray, yaw: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The human's path for this episode (a recorded reach or the model, then perturbed); its start pose."""
        quat = yaw_quat(yaw)
        if self.reaches:
            self.current_reach = self.reaches[int(self.np_random.integers(len(self.reaches)))]
            offset = self.np_random.uniform(-self.options.plane_offset, self.options.plane_offset, size=2)
            world["grasp_point_offset"] = [float(v) for v in offset]  # (m) the recorded path's, in info["world"]
            replay = self._user_path(self._replay(self.current_reach, grasp + np.array([*offset, 0.0]), yaw))
            start, quat = replay.position, replay.quat
            self.transport, self.episode_steps = replay, replay.n_steps
        else:
            lift_goal = grasp + np.array([0.0, 0.0, self.options.lift_distance])
            pieces = self._pieces(world["transport_duration"]) if world["transport_duration"] else self._piece_durations
            waypoints = np.array([start, grasp, lift_goal])
            min_jerk = MinimumJerkTransport(waypoints, pieces, sc.CONTROL_TIMESTEP, DELTA_FRACTION)
            self.transport, self.episode_steps = min_jerk, min_jerk.n_steps + 1
            if world["speed_profile"] or world["tremor_amplitude"]:
                path = rollout_positions(min_jerk)
                if world["speed_profile"]:
                    path = warp_piece(path, round(pieces[0] / sc.CONTROL_TIMESTEP), world["speed_profile"])
                self.transport = PathTransport(path, np.tile(quat, (len(path), 1)))
        if world["tremor_amplitude"]:
            assert isinstance(self.transport, PathTransport)  # a path computed in advance, above
            tremor = world["tremor_amplitude"]
            offsets = tremor_offsets(len(self.transport.positions), sc.CONTROL_TIMESTEP, **tremor)
            self.transport.positions = self.transport.positions + offsets
            start = self.transport.positions[0]
        return start, quat

    def _reward(self, lift: float) -> float:
        return 1.0 if lift >= self.options.lift_threshold else 0.0

    # ----------------------------------------------------------------------------------------------
    @staticmethod
    def _pieces(duration: float) -> tuple[float, float]:
        """Approach T/2 then lift T/3 (SPEC 2), each rounded to whole control steps (s)."""
        dt = sc.CONTROL_TIMESTEP
        return round(duration / 2 / dt) * dt, round(duration / 3 / dt) * dt

    def _sample_reach(
        self, clearance: float = 0.0, sideways: float = 0.0, object_height: float = 2 * sc.OBJECT_HALF_HEIGHT
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """Start, grasp point and hand yaw (rad). `clearance` (m) moves both back (a wider object),
        `sideways` (m) shifts the start only; the grasp height scales with the object's height."""
        rng = self.np_random
        r = rng.uniform(*self.options.start_radius)
        theta = rng.uniform(*self.options.start_angle)
        grasp_z = rng.uniform(*self.options.grasp_height)
        # The palm faces the object: hand +x points from the start towards the object's axis.
        yaw = theta + math.pi
        forward = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        lateral = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
        # Object at the origin; the palm centre sits behind it and shifted so the object is on the finger side.
        ahead, across = self.hand.grasp_offset
        side = -across * lateral
        grasp = -(ahead + clearance) * forward + side
        if object_height != 2 * sc.OBJECT_HALF_HEIGHT:
            grasp_z = max(grasp_z * object_height / (2 * sc.OBJECT_HALF_HEIGHT), MIN_GRASP_HEIGHT)
        grasp[2] = grasp_z
        start = -(r + clearance) * forward + side + sideways * lateral
        start[2] = self.options.start_height
        return start, grasp, yaw

    def _replay(self, reach: HumanReach, grasp_point: np.ndarray, heading: float) -> HumanReachTransport:
        return HumanReachTransport(reach, grasp_point, heading, sc.CONTROL_TIMESTEP, self.options.time_stretch)

    def _user_path(self, replay: HumanReachTransport) -> HumanReachTransport | UserReplay:
        """The recording as this environment's user plays it (`user`: the replay itself by default)."""
        o = self.options
        if o.user == "replay":
            return replay
        return UserReplay(replay, o.user, sc.CONTROL_TIMESTEP, o.reaction_time, o.max_wait, o.hurry)

    def holds_object(self, closing: bool = True) -> bool:
        """What a watching user takes for a grip: at least two digits on the object, or the hand on it, told to
        close (`closing`), with its closure settled (changed less than SETTLE_CLOSURE over the last SETTLE_TIME,
        the closures `_move_wrist` keeps): the object stops the fingers."""
        bodies = [body for _, body in self.object_contacts()]
        digits = {self._finger_of_body[body] for body in bodies if body in self._finger_of_body}
        closures = self._recent_closure
        settled = len(closures) == closures.maxlen and max(closures) - min(closures) < SETTLE_CLOSURE
        return len(digits) >= 2 or (bool(bodies) and closing and settled)

    def _set_hand_closure(self, closure: float) -> None:
        """Proximal joints at `closure`, coupled joints where their couplings put them, held joints held."""
        q, ctrl = self.data.qpos, self.data.ctrl
        q[self._proximal_qadr] = self._proximal_open + closure / self._inv_proximal_span
        for target, source, poly, inverse in self._couplings:
            x = q[source]
            if inverse:
                q[target] = (x - poly[0]) / poly[1]
            else:
                q[target] = poly[0] + x * (poly[1] + x * (poly[2] + x * (poly[3] + x * poly[4])))
        for qadr, actuator, value in self._held:
            q[qadr] = value
            ctrl[actuator] = value

    def _validate_action(self, action: np.ndarray) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64)
        n = self.action_space.shape[0]
        if a.shape != (n,):
            if n == 1 and a.shape == ():
                a = a.reshape(1)
            else:
                mode = self.options.action_mode
                raise ValueError(f"action must have shape ({n},) for action_mode={mode!r}, got {a.shape}")
        values = a.tolist()  # (a few Python floats are quicker to check than a small array)
        if not math.isfinite(sum(values)):  # NaN or inf anywhere makes the sum non-finite
            raise ValueError(f"action must be finite, got {values}")
        if min(values) >= -1.0 and max(values) <= 1.0:
            return a
        return np.minimum(np.maximum(a, -1.0), 1.0)

    # ----------------------------------------------------------------------------------------------
    # Physics reads.
    def _r_rel(self) -> np.ndarray:
        """Object position minus palm centre (m)."""
        return self._qpos[self._obj_qadr : self._obj_qadr + 3] - self._site_xpos[self._palm_site]

    def closure(self) -> float:
        """Hand closure h: the largest normalized flexion of the five proximal joints (0 open, 1 closed)."""
        flex = (self._qpos[self._proximal_qadr] - self._proximal_open) * self._inv_proximal_span
        return max(flex.tolist())  # Python's max beats ndarray.max on five values

    def table_force(self) -> float:
        """The sum of the normal forces between the hand and the table now (N): how hard the hand presses on it."""
        m, d = self.model, self.data
        table, force, total = m.geom("table").id, np.zeros(6), 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            other = c.geom2 if c.geom1 == table else c.geom1 if c.geom2 == table else -1
            if other >= 0 and m.body_rootid[m.geom_bodyid[other]] == self._hand_body:
                mujoco.mj_contactForce(m, d, i, force)
                total += force[0]
        return total

    def _state_layout(self, obs_set: str) -> list[tuple[str, int, int]]:
        """(element, start, stop) of each element of state observation set `obs_set`, cached."""
        if obs_set not in self._layouts:
            self._layouts[obs_set] = obs_set_layout(obs_set, self.hand.n_joints)
        return self._layouts[obs_set]

    def state_observation(self, obs_set: str) -> np.ndarray:
        """The noiseless observation vector of state set `obs_set` (O0-O5) now, whatever this environment's own
        set: what a state-based teacher sees of the student's world (`prosthetic-grasp distill`)."""
        if obs_set not in OBS_SETS:
            raise ValueError(f"state_observation needs a state set ({', '.join(OBS_SETS)}), got {obs_set!r}")
        r_rel = self._r_rel()
        distance = math.hypot(float(r_rel[0]), float(r_rel[1]))
        return self._state_vector(self._state_layout(obs_set), r_rel, distance, self.closure())

    def sensed(self, closure: float | None = None) -> np.ndarray:
        """What the hand itself measures (O6's "sensed", observations.SENSED_SIZES): joint angles and
        velocities, the hand's velocity, angular velocity and gravity in its own frame, closure (`closure`
        when the caller has read it already)."""
        m, d = self.model, self.data
        joints = self.hand.n_joints
        velocity = np.empty(6)  # angular then linear, in the hand's frame
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, self._hand_body, velocity, 1)
        gravity = -d.xmat[self._hand_body][6:9]  # world -z in the hand's frame: minus the third row of R
        return np.concatenate([d.qpos[self._pos_idx[:joints]], d.qvel[self._vel_idx[:joints]], velocity[3:],
                               velocity[:3], gravity, [self.closure() if closure is None else closure],
                               self._touch_reading])  # fmt: skip

    def _observe(self, lift: float) -> tuple[Observation, dict[str, Any]]:
        """The observation of the chosen set and the info dict, sharing one set of reads."""
        r_rel = self._r_rel()
        rx, ry = float(r_rel[0]), float(r_rel[1])
        distance = math.hypot(rx, ry)
        closure = self.closure()
        if self._touch is not None:  # one reading a step, which the observation and sensed() share
            self._touch_reading = self._touch.read(self.data, self._streams["touch"])
        vector = self.sensed(closure) if self.pixels else self._state_vector(self._layout, r_rel, distance, closure)
        lifted = lift >= self.options.lift_threshold
        info: dict[str, Any] = {
            "object_height": float(lift),
            "closure": closure,
            "distance": distance,
            "normalized_distance": distance / self._initial_distance_xy,
            "is_success": bool(self._episode_return > 0 and lifted),
            "lifted": bool(lifted),
            "episode_return": self._episode_return,
            "time": self._steps * sc.CONTROL_TIMESTEP,
        }
        if self._catalogue:  # which item of daily life this episode carries (what a demonstrator may read)
            info["object"] = self.world["object"]
        if self.current_reach is not None:  # which recording carries the hand (likewise)
            info["reach"] = self.current_reach.name
        if self._sensed is not None:
            vector = self._sense(vector, info, self._sensed)
        if self._history is not None:
            vector = self._stacked(vector)
        if self.palm_camera is None:
            return vector, info
        image = self.palm_camera.capture(self.data, self.world["image_noise"], self._streams["image_noise"])
        return {"image": image, "sensed": vector}, info

    def _state_vector(self, layout: list[tuple[str, int, int]], r_rel: np.ndarray, distance: float, closure: float
                      ) -> np.ndarray:  # fmt: skip
        reading = StepReading(position=self._qpos[self._pos_idx], velocity=self._qvel[self._vel_idx], r_rel=r_rel,
                              distance=distance, initial_distance=self._initial_distance_xy, closure=closure,
                              object_size=self._object_size, touch=self._touch_reading)  # fmt: skip
        return state_vector(layout, reading)

    def _sense(self, obs: np.ndarray, info: dict[str, Any], sensed: deque) -> np.ndarray:
        """Observation noise and delay, applied alike to the observation and the sensed info values."""
        keys = ("closure", "distance", "normalized_distance")
        reading = np.concatenate([obs, [info[k] for k in keys]])
        if self.world["obs_noise"]:
            reading = reading + self._streams["obs_noise"].normal(0.0, self.world["obs_noise"], reading.shape)
        if not sensed:  # at reset: as if the sensors had read this all along
            sensed.extend([reading] * (sensed.maxlen or 1))
        sensed.append(reading)
        late = sensed[0]
        info.update(zip(keys, late[-3:].tolist()))
        return late[:-3].copy()

    def _stacked(self, frame: np.ndarray) -> np.ndarray:
        """`frame` followed by the frames obs_history_step, 2 obs_history_step, ... control steps before it; at
        reset the history is as if the hand had rested there all along (as the sensor delay's)."""
        history = self._history
        assert history is not None
        if not history:
            history.extend([frame] * (history.maxlen or 1))
        else:
            history.append(frame)
        step = self.options.obs_history_step
        return np.concatenate([history[-1 - i * step] for i in range(self.options.obs_history)])

    # ----------------------------------------------------------------------------------------------
    def object_contacts(self) -> list[tuple[int, int]]:
        """(contact index, hand body) of each contact between the hand and the object now."""
        m, d, found = self.model, self.data, []
        for i in range(d.ncon):
            g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
            if self._object_geom in (g1, g2):
                body = int(m.geom_bodyid[g2 if g1 == self._object_geom else g1])
                if m.body_rootid[body] == self._hand_body:
                    found.append((i, body))
        return found

    def hand_object_contacts(self) -> int:
        """Number of contacts between the hand and the object now."""
        return len(self.object_contacts())

    def render(self) -> np.ndarray | None:
        """An RGB frame (height, width, 3) from the scene camera, when render_mode='rgb_array'."""
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            self._renderer = make_renderer(self.model, self.height, self.width)
        self._renderer.update_scene(self.data, camera=self.camera)
        return self._renderer.render()

    def close(self) -> None:
        """Release the renderers."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self.palm_camera is not None:
            self.palm_camera.close()

    def __getstate__(self) -> dict[str, Any]:
        """What continues the episode exactly: the physics state, the transport, the generators, the sensed
        history and the episode's draws; not the compiled model and its data, which are rebuilt."""
        state = self.__dict__.copy()
        state["_renderer"] = None  # an OpenGL context cannot be pickled; a copy makes its own.
        for views in DATA_VIEWS:  # views into self.data, re-made after unpickling
            del state[views]
        state["reaches"] = ()  # the recordings are re-read (a cached load), not copied into every checkpoint
        del state["model"], state["data"]
        physics = np.empty(mujoco.mj_stateSize(self.model, PHYSICS_STATE))
        mujoco.mj_getState(self.model, self.data, physics, PHYSICS_STATE)
        state["_physics"] = physics
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        physics = state.pop("_physics", None)
        defaults: dict[str, Any] = {"pixels": False, "palm_camera": None, "_layouts": {}, "_carry": None,
                                    "_catalogue": (), "_handle_geom": -1, "_touch_sites": (), "_touch": None,
                                    "_touch_reading": np.zeros(0),
                                    "_recent_closure": deque(maxlen=11)}  # (what 0.4 lacked)  # fmt: skip
        self.__dict__.update({**defaults, **state})
        self.reaches = self.options.human_reaches()
        # A pickle from before a randomization family existed lacks its draw: off (None), as it was then.
        self.world = {**dict.fromkeys(self.randomization.sample_names()), **self.world}
        self.hand = load_hand(self.options.hand)
        self._sizes = element_sizes(self.hand.n_joints, len(self._touch_sites))
        carry = self._carry  # (its wrist velocity; the model it changed is rebuilt below)
        if physics is None:  # a pickle of prosthetic-grasp 0.3 holds its own (maybe randomized) model and data
            self._read_hand_indices()
        else:
            self.model = self._build_model()
            self.data = mujoco.MjData(self.model)
            self._read_model_indices()
            if self.palm_camera is not None:
                self.palm_camera.model = self.model
            self._apply_world(self.world)
            if carry is not None and self._carry is not None:
                self._carry.velocity, self._carry.angular_velocity = carry.velocity, carry.angular_velocity
            mujoco.mj_setState(self.model, self.data, physics, PHYSICS_STATE)
            mujoco.mj_forward(self.model, self.data)
        self._bind_data()

    def _bind_data(self) -> None:
        """Views into self.data that each step reads (DATA_VIEWS): an MjData attribute costs a new view per read."""
        d, w = self.data, mujoco.mjtWarning
        self._divergence_stats = [d.warning[k] for k in (w.mjWARN_BADQPOS, w.mjWARN_BADQVEL, w.mjWARN_BADQACC)]
        self._qpos, self._qvel, self._ctrl = d.qpos, d.qvel, d.ctrl
        self._mocap_pos, self._site_xpos = d.mocap_pos, d.site_xpos

    def _divergence_warnings(self) -> int:
        bad_qpos, bad_qvel, bad_qacc = self._divergence_stats
        return bad_qpos.number + bad_qvel.number + bad_qacc.number
