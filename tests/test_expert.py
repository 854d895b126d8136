"""The scripted expert (eq. 5) against random and always-close actions."""

import json

import numpy as np
import pytest
from conftest import rollout

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.expert import AlwaysClosePolicy, ExpertActionInfo, RandomPolicy, ScriptedExpert


def _success_and_returns(policy, episodes, seed=1000, **env_kwargs):
    env = ProstheticGraspEnv(**env_kwargs)
    results = [rollout(env, policy, seed + i) for i in range(episodes)]
    return np.mean([info["is_success"] for _, info, _, _ in results]), [r for r, *_ in results]


def test_expert_succeeds_and_reaches_the_papers_return():
    rate, returns = _success_and_returns(ScriptedExpert(), 24)
    assert rate >= 0.95
    assert 40 <= max(returns) <= 44


def test_expert_drives_five_fingers_too():
    rate, _ = _success_and_returns(ScriptedExpert(n_actions=5), 8, action_mode="fingers")
    assert rate >= 0.85


@pytest.mark.parametrize("policy", [RandomPolicy(seed=0), AlwaysClosePolicy()], ids=["random", "close"])
def test_random_and_always_close_fail(policy):
    rate, returns = _success_and_returns(policy, 16)
    assert rate < 0.05


@pytest.mark.slow
def test_expert_200_episodes_success_and_max_return():
    rate, returns = _success_and_returns(ScriptedExpert(), 200, seed=0)
    assert rate >= 0.95
    assert 42 <= max(returns) <= 44


@pytest.mark.slow
@pytest.mark.parametrize("policy", [RandomPolicy(seed=1), AlwaysClosePolicy()], ids=["random", "close"])
def test_random_and_always_close_fail_200_episodes(policy):
    rate, _ = _success_and_returns(policy, 200, seed=0)
    assert rate < 0.05


def test_expert_phases_follow_eq5():
    expert = ScriptedExpert()
    far = {"closure": 0.5, "normalized_distance": 0.9, "distance": 0.3}
    near = {"closure": 0.5, "normalized_distance": 0.1, "distance": 0.06}
    assert expert.act(far)[0] == pytest.approx(2 * (0.2 - 0.5))
    assert expert.act(near)[0] == pytest.approx(2 * (0.8 - 0.5))
    short_reach = {"closure": 0.5, "normalized_distance": 0.2, "distance": 0.05}
    assert expert.is_closing(short_reach)
    assert expert.act({"closure": 0.0, "normalized_distance": 0.1, "distance": 0.05})[0] == 1.0  # clipped


@pytest.mark.parametrize("kwargs", [dict(gain=0), dict(h_open=1.5), dict(n_actions=0), dict(critical_distance=-1)])
def test_bad_expert_parameters_raise(kwargs):
    with pytest.raises(ValueError):
        ScriptedExpert(**kwargs)


def test_expert_action_wrapper_puts_the_expert_action_into_info():
    env = ExpertActionInfo(ProstheticGraspEnv())
    obs, info = env.reset(seed=0)
    assert info["expert_action"].shape == (1,)
    _, _, _, _, info2 = env.step(info["expert_action"])
    assert info2["expert_action"] == pytest.approx(ScriptedExpert().act(info2))


def test_a_correction_of_zero_through_the_residual_wrapper_is_the_expert():
    from prosthetic_grasp.experiments.rollout import run_episode
    from prosthetic_grasp.expert import ResidualOnExpert

    env = ResidualOnExpert(ProstheticGraspEnv())
    zero = run_episode(env, lambda obs, info: np.zeros(1, np.float32), 5)
    expert = run_episode(ProstheticGraspEnv(), ScriptedExpert(), 5)
    assert zero.success and zero.episode_return == pytest.approx(expert.episode_return)
    assert not run_episode(env, lambda obs, info: -np.ones(1, np.float32), 5).success  # held open: no grasp


def test_expert_presets_and_the_reach_expert_on_both_transports(capsys):
    from prosthetic_grasp.cli import main
    from prosthetic_grasp.expert.scripted_expert import EXPERT_PRESETS

    assert ScriptedExpert.preset("paper") == ScriptedExpert()
    reach = ScriptedExpert.preset("reach", n_actions=5)
    assert reach.n_actions == 5 and reach.h_open == EXPERT_PRESETS["reach"]["h_open"]
    with pytest.raises(ValueError, match="unknown expert 'best'"):
        ScriptedExpert.preset("best")
    assert main(["rollout", "--policy", "reach-expert", "--episodes", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["success_rate"] == 1.0  # the paper's world still grasped
    assert main(["train", "--expert", "best", "--frames", "100"]) == 2
    assert "unknown expert 'best'; choose one of paper, reach" in capsys.readouterr().err


def test_a_member_of_the_family_is_an_expert_by_its_index():
    from prosthetic_grasp.experiments.training.config import ConfigError, make_config
    from prosthetic_grasp.expert.scripted_expert import FAMILY, make_expert

    member = make_expert("member:42")
    assert isinstance(member, ScriptedExpert)
    assert {k: getattr(member, k) for k in FAMILY[42]} == FAMILY[42]
    assert make_config("human", expert="member:42").expert == "member:42"
    with pytest.raises(ConfigError, match=r"choose one of paper, reach, open, object, oracle, member:0-47$"):
        make_config(expert="member:48")
    from prosthetic_grasp.experiments.studies.loso_oracle import expert_member  # (the column a LOSO report reads)

    assert expert_member("member:42") == 42 and FAMILY[expert_member("reach")]["critical_distance"] == 0.3
