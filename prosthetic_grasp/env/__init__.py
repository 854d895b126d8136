"""The grasping world: hand and cylinder scene, human transport model, and the Gymnasium environment."""

from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError, ProstheticGraspEnv
from prosthetic_grasp.env.observations import OBS_SETS, obs_set_size

__all__ = ["ProstheticGraspEnv", "PhysicsDivergenceError", "OBS_SETS", "obs_set_size"]
