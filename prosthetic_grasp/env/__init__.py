"""The grasping world: hand and cylinder scene, human transport model, and the Gymnasium environment."""

from prosthetic_grasp.env.rendering import choose_backend

choose_backend()  # before anything imports MuJoCo, which reads MUJOCO_GL once

from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError, ProstheticGraspEnv  # noqa: E402
from prosthetic_grasp.env.observations import OBS_SETS, obs_set_size  # noqa: E402

__all__ = ["ProstheticGraspEnv", "PhysicsDivergenceError", "OBS_SETS", "obs_set_size"]
