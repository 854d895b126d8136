"""ProstheticGrasp-v0: a prosthetic hand carried by a human reach grasps and lifts a cylinder.

The task: rewards, episode ends, observations and the human's carry. It composes the scene (env/scene.py: the
model, its data and what is read of them), the reach (env/reach_sampling.py), the sensing between the world and the
observation (env/sensing.py) and what a pickle holds (env/pickled_state.py)."""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from prosthetic_grasp.env import scene_constants as sc
from prosthetic_grasp.env.actions import checked_action
from prosthetic_grasp.env.catalogue import CatalogueItem
from prosthetic_grasp.env.hands import HandSpec, load_hand
from prosthetic_grasp.env.hold_walk import HoldTest, hold_steps
from prosthetic_grasp.env.human_reaches import HumanReach
from prosthetic_grasp.env.observations import (
    OBS_SETS,
    PIXEL_OBS_SETS,
    StepReading,
    element_sizes,
    obs_set_layout,
    pixel_space,
    sensed_size,
    state_space,
    state_vector,
)
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.env.palm_camera import PalmCamera, palm_camera_for
from prosthetic_grasp.env.pickled_state import env_state, restore_env
from prosthetic_grasp.env.randomization import option_streams
from prosthetic_grasp.env.reach_sampling import episode_transport, longest_episode, object_facing, sample_reach
from prosthetic_grasp.env.rendering import make_renderer
from prosthetic_grasp.env.scene import Scene
from prosthetic_grasp.env.sensing import Sensing
from prosthetic_grasp.env.transport import PathTransport, Transport
from prosthetic_grasp.env.user_model import SETTLE_STEPS, UserReplay, sees_grip

RENDER_MODES: tuple[str, ...] = ("rgb_array",)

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

    `randomization` (a `DomainRandomization` or a dict of option -> (low, high)) varies the world at each reset: object
    size, mass, friction and shape; the reach's duration, speed profile, sideways start offset and tremor; observation
    noise and delay; actuator strength. All off by default (the paper's world); see `env/randomization.py`. With
    observation noise or delay, the observation and the sensed values in info (closure, distance, normalized_distance)
    are noisy and late alike; object_height, lifted and is_success stay true. `info["world"]` at reset holds the draw.
    `objects` ("ycb" and/or item names; env/objects.py) replaces the cylinder by an item of the catalogue drawn at each
    reset (cans, boxes, bottles, a mug, fruit, balls at their published sizes and masses; boxes and mugs at any yaw);
    `info["world"]["object"]` names it. `carry="compliant"` (env/carry.py) carries the hand through a human arm's
    stiffness, damping and force limits about the wrist pose instead of the paper's rigid weld.

    ## Version history
    v0 (0.1 on): the one version; its defaults are the paper's world. The benchmark's tasks fix worlds of it under
    ids of their own, each versioned (prosthetic_grasp/tasks.py; the v1 tasks since 2026-12-24).

    ## Episode End
    Terminated when the object's centre of mass drops `drop_tolerance` (0.5 cm) below rest (it was
    knocked over). Truncated after 251 control steps (50 Hz), when the lift has ended; with human reaches,
    when the stretched recording and a 0.4 s hold have ended (`episode_steps`, at most `max_episode_steps`).
    `info["is_success"]` is true when the episode earned reward and the object is still lifted. With
    `success="hold"` the episode goes on after the lift: the wrist bounces as a walking person carries the object
    (3.1 cm peak to peak at 1.7 steps/s, 4 steps, 2.36 s; env/hold_walk.py), and success is judged at its end.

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
        self._object_size = (sc.OBJECT_RADIUS, 2 * sc.OBJECT_HALF_HEIGHT)  # (m) until a reset places one
        self.sensing = Sensing(options.obs_history, options.obs_history_step)

        self.hand: HandSpec = load_hand(options.hand)
        # Touch sensors where an observation reads them: obs_extra touch, or O6 with a hand that declares them.
        wants_touch = "touch" in options.extra_elements() or self.pixels
        self._touch_sites: tuple[str, ...] = self.hand.touch_sites if wants_touch else ()
        self._sizes = element_sizes(self.hand.n_joints, len(self._touch_sites))
        self._touch_reading = np.zeros(len(self._touch_sites))
        self._recent_closure: deque = deque(maxlen=SETTLE_STEPS)
        self._catalogue: tuple[CatalogueItem, ...] = options.object_draw()  # (repeated by weight)
        self.scene = Scene(options, self.hand, any(i.shape == "mug" for i in self._catalogue), self._touch_sites)
        cameras = [self.model.camera(i).name for i in range(self.model.ncam)]
        if camera == "palm" and camera not in cameras and self.hand.camera:
            self.camera = self.hand.camera  # the hand's palm camera, whatever its model names it
        elif camera not in cameras:
            raise ValueError(f"unknown camera {camera!r}; the scene has {', '.join(cameras)}")
        self._renderer: mujoco.Renderer | None = None

        self.max_episode_steps = longest_episode(options, self.reaches, randomization.transport_duration or ())
        if options.success == "hold":
            self.max_episode_steps += hold_steps(sc.CONTROL_TIMESTEP)
        self.episode_steps = self.max_episode_steps
        self.action_space = spaces.Box(-1.0, 1.0, (options.n_actions(),), dtype=np.float32)
        self._layouts: dict[tuple[str, ...], list[tuple[str, int, int]]] = {}  # (set, extra...) -> its layout
        self.palm_camera: PalmCamera | None = None
        if self.pixels:
            self.palm_camera = palm_camera_for(self.model, self.hand.name, self.hand.camera, options.obs_set,
                                               options.image_size, options.image_channels)  # fmt: skip
            n_sensed = sensed_size(self.hand.n_joints, len(self._touch_sites))
            self.observation_space = pixel_space(self.palm_camera.shape, n_sensed)
        else:
            self._layout = obs_set_layout(options.obs_set, self.hand.n_joints, options.extra_elements(),
                                          len(self._touch_sites))  # fmt: skip
            self.observation_space = state_space(self.obs_elements, self._sizes, options.obs_history)

        self.transport: Transport | None = None
        self._steps, self._episode_return, self._initial_distance_xy = 0, 0.0, 1.0

    model = property(lambda self: self.scene.model, doc="The compiled scene, with this episode's draws written in.")
    data = property(lambda self: self.scene.data, doc="The scene's MjData.")

    def step(self, action: np.ndarray) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Apply one finger command for one control step (10 physics steps)."""
        if self.transport is None:
            raise RuntimeError("call reset() before step()")
        command = checked_action(action, self.action_space.shape[0], self.options.action_mode)
        scene = self.scene
        model, d = scene.model, scene.data
        scene.ctrl[scene.act_slice] = command * scene.closing_speed
        warnings_before = scene.divergence_warnings()
        carry = scene.carry
        if carry is None:
            self._move_wrist(command)
            mujoco.mj_step(model, d, nstep=scene.n_substeps)
        else:  # the compliant arm pulls the hand towards the wrist pose as it moves
            mocap = scene.mocap_id
            start = (d.mocap_pos[mocap].copy(), d.mocap_quat[mocap].copy())
            self._move_wrist(command)
            carry.command(d, start, (d.mocap_pos[mocap], d.mocap_quat[mocap]), sc.CONTROL_TIMESTEP)
            mujoco.mj_step(model, d, nstep=scene.n_substeps)
        if scene.divergence_warnings() != warnings_before:
            raise PhysicsDivergenceError(
                "MuJoCo found NaN, infinite or huge positions, velocities or accelerations in control step"
                f" {self._steps + 1} (t={self._steps * sc.CONTROL_TIMESTEP:.2f} s)"
                " and reset the simulation; this episode cannot continue"
            )
        self._steps += 1

        lift = scene.object_height() - self._rest_height
        if not math.isfinite(lift):
            raise PhysicsDivergenceError(f"non-finite object state at t={d.time:.3f} s")
        reward = self._reward(lift)
        self._episode_return += reward
        terminated = bool(lift < -self.options.drop_tolerance)
        # the recording played out, or the walk after the lift ended
        user_done = isinstance(self.transport, UserReplay | HoldTest) and self.transport.finished
        ended = self._steps >= self.episode_steps or user_done
        truncated = bool(ended and not terminated)
        obs, info = self._observe(lift)
        return obs, reward, terminated, truncated, info

    def _move_wrist(self, command: np.ndarray) -> None:
        """The human's wrist (the mocap body) to the transport's next pose (`command`: the fingers' this step)."""
        assert self.transport is not None
        scene = self.scene
        inner = self.transport.inner if isinstance(self.transport, HoldTest) else self.transport
        if isinstance(inner, UserReplay):  # the user watches the hand before moving on
            assert isinstance(self.transport, UserReplay | HoldTest)
            self._recent_closure.append(scene.closure())
            self.transport.see(self.holds_object(closing=bool(np.mean(command) > 0)))
        scene.mocap_pos[scene.mocap_id] = self.transport.step()
        if self.reaches and isinstance(inner, PathTransport | UserReplay):  # a recorded reach turns the hand
            assert isinstance(self.transport, PathTransport | UserReplay | HoldTest)
            scene.data.mocap_quat[scene.mocap_id] = self.transport.quat

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Sample a new reach and put the hand, half closed, at its start."""
        super().reset(seed=seed)
        scene = self.scene
        if seed is not None:
            self._streams = option_streams(seed)
        world = self.world = self.randomization.sample(self._streams)
        if self._catalogue:  # one item of daily life, and its yaw relative to the approach if it has a front
            rng = self._streams["objects"]
            item = self._catalogue[int(rng.integers(len(self._catalogue)))]
            world["object"], world["object_turn"] = item.name, float(rng.uniform(0, 2 * math.pi)) if item.turns else 0.0
        placed = scene.apply_world(world)
        self._rest_height = placed.rest_height
        self._object_size = (placed.radius, placed.height)
        if self.options.object_size_error:  # an estimate's error, the same all episode (within 3 sd)
            sd = self.options.object_size_error
            error = np.clip(self._streams["object_size_error"].normal(0.0, sd, 2), -3 * sd, 3 * sd)
            self._object_size = (placed.radius * (1 + error[0]), placed.height * (1 + error[1]))
        mujoco.mj_resetData(scene.model, scene.data)
        start, grasp, yaw = sample_reach(self.np_random, self.options, self.hand, placed.radius - sc.OBJECT_RADIUS,
                                         world["lateral_offset"] or 0.0, placed.height)  # fmt: skip
        facing = object_facing(world, yaw)
        path = episode_transport(self.np_random, self.options, self.reaches, world, start, grasp, yaw)
        transport, steps = path.transport, path.n_steps
        if self.options.success == "hold":  # then the person walks off with it (env/hold_walk.py)
            transport = HoldTest(transport, path.n_steps, sc.CONTROL_TIMESTEP, user=isinstance(transport, UserReplay))
            steps = transport.n_steps
        self.transport, self.episode_steps, self.current_reach = transport, steps, path.reach
        scene.place(path.start, path.quat, self._rest_height, facing, self.hand.initial_closure)
        self._steps, self._episode_return = 0, 0.0
        self._initial_distance_xy = float(np.linalg.norm(scene.r_rel()[:2]))
        self.sensing.reset(world["obs_noise"], world["obs_delay"])
        if scene.touch is not None:
            scene.touch.new_parts(self._streams["touch"])
        self._recent_closure.clear()
        obs, info = self._observe(scene.object_height() - self._rest_height)
        info["world"] = {k: v for k, v in world.items() if v is not None}
        return obs, info

    def _reward(self, lift: float) -> float:
        return 1.0 if lift >= self.options.lift_threshold else 0.0

    def holds_object(self, closing: bool = True) -> bool:
        """Whether a watching user takes what the hand does now for a grip (user_model.sees_grip), over the
        closures `_move_wrist` keeps."""
        bodies = [body for _, body in self.scene.object_contacts()]
        return sees_grip(bodies, self.scene.finger_of_body, self._recent_closure, closing)

    # What is read of the scene (env/scene.py says what each is).
    def closure(self) -> float:
        return self.scene.closure()

    def table_force(self) -> float:
        return self.scene.table_force()

    def object_contacts(self) -> list[tuple[int, int]]:  # (contact index, hand body)
        return self.scene.object_contacts()

    def hand_object_contacts(self) -> int:
        return len(self.scene.object_contacts())

    def sensed(self, closure: float | None = None) -> np.ndarray:
        """What the hand itself measures now (O6's "sensed"; Scene.sensed); `closure` if read already."""
        return self.scene.sensed(self.scene.closure() if closure is None else closure, self._touch_reading)

    def state_observation(self, obs_set: str, extra: tuple[str, ...] = ()) -> np.ndarray:
        """State set `obs_set` (O0-O5) and `extra` elements now, whatever this environment's own set, free of noise
        and delay: what a state teacher sees of the student's world (`distill`; touch: its sensors' reading)."""
        if obs_set not in OBS_SETS or ("touch" in extra and not self._touch_sites):
            raise ValueError(f"state_observation needs a state set ({', '.join(OBS_SETS)}), got {obs_set!r}, and "
                             "for touch the hand's sensors in this environment")  # fmt: skip
        key = (obs_set, *extra)
        if key not in self._layouts:
            self._layouts[key] = obs_set_layout(obs_set, self.hand.n_joints, extra, len(self._touch_sites))
        r_rel = self.scene.r_rel()
        distance = math.hypot(float(r_rel[0]), float(r_rel[1]))
        return self._state_vector(self._layouts[key], r_rel, distance, self.scene.closure())

    def _observe(self, lift: float) -> tuple[Observation, dict[str, Any]]:
        """The observation of the chosen set and the info dict, sharing one set of reads."""
        scene = self.scene
        r_rel = scene.r_rel()
        rx, ry = float(r_rel[0]), float(r_rel[1])
        distance = math.hypot(rx, ry)
        closure = scene.closure()
        if scene.touch is not None:  # one reading a step, which the observation and sensed() share
            self._touch_reading = scene.touch.read(scene.data, self._streams["touch"])
        if self.pixels:
            vector = scene.sensed(closure, self._touch_reading)
        else:
            vector = self._state_vector(self._layout, r_rel, distance, closure)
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
        vector = self.sensing(vector, info, self._streams["obs_noise"])
        if self.palm_camera is None:
            return vector, info
        image = self.palm_camera.capture(scene.data, self.world["image_noise"], self._streams["image_noise"])
        return {"image": image, "sensed": vector}, info

    def _state_vector(self, layout: list[tuple[str, int, int]], r_rel: np.ndarray, distance: float, closure: float
                      ) -> np.ndarray:  # fmt: skip
        scene = self.scene
        reading = StepReading(position=scene.qpos[scene.pos_idx], velocity=scene.qvel[scene.vel_idx], r_rel=r_rel,
                              distance=distance, initial_distance=self._initial_distance_xy, closure=closure,
                              object_size=self._object_size, touch=self._touch_reading)  # fmt: skip
        return state_vector(layout, reading)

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
        """What continues the episode exactly (env/pickled_state.py): not the compiled model, which is rebuilt."""
        return env_state(self)

    def __setstate__(self, state: dict[str, Any]) -> None:
        restore_env(self, state)
