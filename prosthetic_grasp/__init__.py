"""prosthetic-grasp: a prosthetic hand learns to grasp with SAC guided by a scripted expert.

Importing the package registers the Gymnasium environment `ProstheticGrasp-v0` and the benchmark tasks
(prosthetic_grasp/tasks.py: `ProstheticGrasp-Paper-v1`, `-Reach-v1`, `-Prosthesis-v1`, `-YCB-v1` and the camera
variants).
"""

from importlib import metadata

import gymnasium as gym

__version__ = metadata.version("prosthetic-grasp")  # one owner: pyproject.toml

ENV_ID = "ProstheticGrasp-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="prosthetic_grasp.env.grasp_env:ProstheticGraspEnv")

from prosthetic_grasp.tasks import register_tasks  # noqa: E402 - after the version it may read

register_tasks()
