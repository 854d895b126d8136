"""What a pickled environment holds (a checkpoint's collection streams pickle theirs), and how the pickle of an older
version is read: 0.4 kept the scene's indices and MuJoCo's state in the environment itself, 0.3 the whole model and
data as well."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from prosthetic_grasp.env.hands import load_hand
from prosthetic_grasp.env.observations import element_sizes
from prosthetic_grasp.env.scene import Scene
from prosthetic_grasp.env.sensing import Sensing
from prosthetic_grasp.env.user_model import SETTLE_STEPS

FLAT_SCENE: tuple[str, ...] = (
    "_hand_body", "_hand_qadr", "_obj_qadr", "_pos_idx", "_vel_idx", "_hand_dofadr", "_proximal_qadr",
    "_proximal_open", "_inv_proximal_span", "_closing_speed", "_act_slice", "_mocap_id", "_palm_site",
    "_object_geom", "_object_body", "_object_defaults", "_handle_geom", "_finger_of_body", "_act_gain", "_act_force",
    "_n_substeps", "_couplings", "_held", "_materials", "_palm_camera_id", "_appearance", "_appearance_changed",
    "_piece_durations", "_touch", "_carry", "_sensed", "_history", "_physics", "model", "data",
    "_divergence_stats", "_qpos", "_qvel", "_ctrl", "_mocap_pos", "_site_xpos",
)  # fmt: skip
"""What 0.3 and 0.4 pickled in the environment itself, which the scene and the sensing now hold."""

MISSING_IN_OLDER: dict[str, Any] = {"pixels": False, "palm_camera": None, "_layouts": {}, "_catalogue": (),
                                    "_touch_sites": (), "_touch_reading": np.zeros(0)}  # fmt: skip
"""What an older pickle may lack, as it was before it existed (and `_recent_closure`, made below)."""


def env_state(env: Any) -> dict[str, Any]:
    """What continues the episode exactly (`env`: a ProstheticGraspEnv, which imports this module): the scene
    (which pickles its draws and MuJoCo's state, not its model), the transport, the generators, the sensed history
    and the episode's draws; no renderer."""
    state = env.__dict__.copy()
    state["_renderer"] = None  # an OpenGL context cannot be pickled; a copy makes its own.
    state["reaches"] = ()  # the recordings are re-read (a cached load), not copied into every checkpoint
    return state


def restore_env(env: Any, state: dict[str, Any]) -> None:
    """Fill `env` from `state`: this version's, or a 0.3 or 0.4 pickle's (read by `_from_flat`)."""
    if "scene" not in state:
        state = _from_flat(state)
    env.__dict__.update(state)
    env.reaches = env.options.human_reaches()
    # A pickle from before a randomization family existed lacks its draw: off (None), as it was then.
    env.world = {**dict.fromkeys(env.randomization.sample_names()), **env.world}
    env.hand = env.scene.hand
    env._sizes = element_sizes(env.hand.n_joints, len(env._touch_sites))
    if env.palm_camera is not None:
        env.palm_camera.model = env.scene.model


def _from_flat(old: dict[str, Any]) -> dict[str, Any]:
    """This version's state from an environment pickled by 0.4 (indices and MuJoCo's state in the environment) or
    0.3 (its own, maybe randomized, model and data instead)."""
    state = {**MISSING_IN_OLDER, "_recent_closure": deque(maxlen=SETTLE_STEPS)}
    state |= {k: v for k, v in old.items() if k not in FLAT_SCENE}
    options, world = state["options"], {**dict.fromkeys(state["randomization"].sample_names()), **state["world"]}
    hand = load_hand(options.hand)
    mug = any(item.shape == "mug" for item in state["_catalogue"])
    if "_physics" in old:
        scene = Scene(options, hand, mug, state["_touch_sites"])
        carry = old.get("_carry")
        touch = old.get("_touch")
        scene.restore(world, old["_physics"], None if carry is None else (carry.velocity, carry.angular_velocity),
                      None if touch is None else touch.__dict__.get("_gain"))  # fmt: skip
    else:  # 0.3: the defaults it read from the model before any draw was written into it
        scene = Scene(options, hand, mug, (), model=old["model"], data=old["data"])
        scene.object_defaults, scene.act_gain, scene.act_force = (old[k] for k in ("_object_defaults", "_act_gain",
                                                                                   "_act_force"))  # fmt: skip
        scene.world = world
    sensing = Sensing(options.obs_history, options.obs_history_step)
    sensing.readings, sensing.noise = old.get("_sensed"), world["obs_noise"]
    if old.get("_history") is not None:
        sensing.frames = old["_history"]
    state["scene"], state["sensing"] = scene, sensing
    return state
