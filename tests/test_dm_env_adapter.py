"""The dm_env view of the task."""

import dm_env
import numpy as np
from dm_env import test_utils

from prosthetic_grasp.env.dm_env_adapter import ProstheticGraspDmEnv
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.expert import ScriptedExpert


class DmEnvConformanceTest(test_utils.EnvironmentTestMixin):
    def make_object_under_test(self):
        return ProstheticGraspDmEnv(seed=0, obs_set="O4")

    def make_action_sequence(self):
        for _ in range(300):
            yield np.array([-0.5], dtype=np.float32)


def test_dm_env_conformance():
    import unittest

    case = type("Case", (DmEnvConformanceTest, unittest.TestCase), {})
    result = unittest.TextTestRunner(verbosity=0).run(unittest.defaultTestLoader.loadTestsFromTestCase(case))
    assert result.wasSuccessful(), result.failures + result.errors


def test_same_episode_as_the_gymnasium_env_with_termination_discount():
    dm, gym_env = ProstheticGraspDmEnv(seed=4), ProstheticGraspEnv()
    expert = ScriptedExpert()
    ts = dm.reset()
    obs, info = gym_env.reset(seed=4)
    np.testing.assert_array_equal(ts.observation, obs)
    total = 0.0
    while not ts.last():
        action = expert.act(dm.last_info)
        ts = dm.step(action)
        obs, reward, term, trunc, info = gym_env.step(action)
        np.testing.assert_array_equal(ts.observation, obs)
        total += ts.reward
    assert ts.discount == 1.0 and trunc and total == info["episode_return"] > 0
    # Always closing knocks the object over: a termination, discount 0.
    ts = dm.reset()
    while not ts.last():
        ts = dm.step(np.ones(1, dtype=np.float32))
    assert ts.step_type == dm_env.StepType.LAST and ts.discount == 0.0
