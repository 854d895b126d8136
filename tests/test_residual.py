"""Residual learning on the scripted expert (the training option `residual`): the agent's action is a correction
added to the expert's command, D' holds corrections of zero, and a policy of zero corrections is the expert."""

import json

import numpy as np
import pytest
import torch
from conftest import random_residual_policy

from prosthetic_grasp.agent.networks import TanhGaussianPolicy
from prosthetic_grasp.agent.normalization import ObservationNormalizer
from prosthetic_grasp.cli import main
from prosthetic_grasp.experiments.deployment.export import export_policy
from prosthetic_grasp.experiments.rollout import run_episode
from prosthetic_grasp.experiments.training.config import ConfigError, TrainConfig, make_config
from prosthetic_grasp.experiments.training.trained_policy import TrainedPolicy, policy_payload
from prosthetic_grasp.experiments.training.trainer import Trainer, make_env
from prosthetic_grasp.expert.scripted_expert import make_expert, with_correction

SMALL = dict(
    frames=300, learning_starts=100, epoch_frames=100, test_every_epochs=2, test_episodes=1,
    checkpoint_every_epochs=2, buffer_size=5000, hidden=32, batch_size=32,
)  # fmt: skip


def test_correction_is_added_to_the_command_and_clipped():
    command = np.array([0.5, -0.9], dtype=np.float32)
    np.testing.assert_allclose(with_correction(command, np.array([0.2, -0.3])), [0.7, -1.0], atol=1e-6)
    np.testing.assert_array_equal(with_correction(command, np.zeros(2)), command)


def test_residual_collection_stores_corrections_and_executes_the_expert_plus_them(tmp_path):
    t = Trainer(make_config(seed=3, **SMALL, residual=True, expert="reach", expert_starts=1.0), tmp_path / "run")
    executed, seen = [], []
    for stream in (t.agent_stream, t.expert_stream):
        step = stream.env.step

        def spy(action, step=step):
            executed.append(np.array(action))
            return step(action)

        stream.env.step = spy

    def act(obs):
        seen.append(dict(t.agent_stream.info))
        return np.array([0.3], dtype=np.float32)

    t.collector.act = act
    t.collector.collect(agent=True)
    led = t.expert_buffer.size  # the expert's lead of an expert-state start: corrections of zero in D'
    assert led >= 1 and not t.expert_buffer.action[:led].any()
    assert executed[led - 1].any()  # while leading, the expert executed its own command
    # The agent's step executed the expert's command at that state plus the correction; D holds the correction.
    assert t.rollout_buffer.size == 1 and t.rollout_buffer.action[0] == pytest.approx(0.3)
    np.testing.assert_allclose(executed[led], with_correction(make_expert("reach").act(seen[0]), np.array([0.3])),
                               atol=1e-6)  # fmt: skip
    before = t.expert_buffer.size
    t.collector.collect(agent=False)
    assert t.expert_buffer.size == before + 1 and not t.expert_buffer.action[before].any()


def test_a_demonstrator_fills_d_prime_with_the_corrections_that_make_the_expert_act_as_it_does(tmp_path):
    config = make_config(seed=3, **SMALL, residual=True, expert="reach", demonstrator="object", objects="plum")
    t = Trainer(config, tmp_path / "run")
    executed, infos = [], []
    step = t.expert_stream.env.step

    def spy(action):
        infos.append(dict(t.expert_stream.info))
        executed.append(np.array(action))
        return step(action)

    t.expert_stream.env.step = spy
    for _ in range(60):
        t.collector.collect(agent=False)
    reach, teacher = make_expert("reach"), make_expert("object")
    for i, info in enumerate(infos):
        correction = np.clip(teacher.act(info) - reach.act(info), -1, 1)
        np.testing.assert_allclose(t.expert_buffer.action[i], correction, atol=1e-6)
        np.testing.assert_allclose(executed[i], with_correction(reach.act(info), correction), atol=1e-6)
    assert np.abs(t.expert_buffer.action[: len(infos)]).max() > 0.1  # the plum's member is not the reach rule
    # The policy corrects the expert it was trained with, not its demonstrator.
    assert t.expert is not t.demonstrator and t.config.expert == "reach"


def test_a_demonstrator_needs_residual_and_a_known_expert():
    with pytest.raises(ConfigError, match="set residual=true"):
        make_config(expert="reach", demonstrator="object")
    with pytest.raises(ConfigError, match="unknown demonstrator 'teacher'; choose one of .*, or leave it empty"):
        make_config(residual=True, demonstrator="teacher")
    old = make_config(residual=True, expert="reach").as_dict()
    del old["demonstrator"]
    assert TrainConfig.from_dict(old).demonstrator == ""


def test_a_residual_policy_of_zero_corrections_is_its_expert():
    config = make_config(residual=True, expert="reach")
    env = make_env(config)
    policy = TanhGaussianPolicy(env.observation_space.shape[0], 1, hidden=32, layers=2)
    for p in policy.parameters():
        p.data.zero_()  # mean 0: tanh(0) = 0, no correction
    payload = policy_payload(policy.state_dict(), ObservationNormalizer(env.observation_space.shape[0]),
                             {**config.as_dict(), "hidden": 32})  # fmt: skip
    residual = TrainedPolicy(payload)
    expert = make_expert("reach")
    for seed in range(3):
        a = run_episode(make_env(config), residual, seed, record=True)
        b = run_episode(make_env(config), lambda obs, info: expert.act(info), seed, record=True)
        assert a.success == b.success and a.episode_return == b.episode_return
        np.testing.assert_array_equal(np.array(a.actions), np.array(b.actions))
    with pytest.raises(ValueError, match="needs the step's info"):
        residual(np.zeros(env.observation_space.shape[0]))
    plain = TrainedPolicy({**payload, "config": {**payload["config"], "residual": False}})
    assert not plain(np.zeros(env.observation_space.shape[0])).any()  # a plain policy is its own action


@pytest.mark.parametrize("obs_set, backend", [("O0", "onnxruntime"), ("O3", "numpy")])
def test_an_exported_residual_policy_commands_what_it_does_in_simulation(obs_set, backend, tmp_path):
    from prosthetic_grasp.runtime import GraspController

    policy, config = random_residual_policy(obs_set)
    controller = GraspController(export_policy(policy, "onnx", tmp_path / "residual.onnx"), backend=backend)
    env = make_env(config)
    ours, reference, corrections = [], [], []
    for seed in (4, 5):
        obs, info = env.reset(seed=seed)
        controller.reset()  # a reach begins: its first measurement is the normalized distance's reference
        done = False
        while not done:
            action = policy(obs, info)
            ours.append(controller(obs))
            reference.append(action)
            corrections.append(action - make_expert("reach").act(info))
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
    assert np.abs(np.array(ours) - np.array(reference)).max() < 1e-5
    assert np.abs(np.array(corrections)).max() > 0.1  # the policy does correct its expert: a real comparison


def test_export_refuses_a_residual_policy_a_controller_cannot_compose(tmp_path):
    policy, _ = random_residual_policy("O5")  # closure and normalized distance, but not the distance in m
    with pytest.raises(ValueError, match="export needs O0, O1, O3 or O4"):
        export_policy(policy, "onnx", tmp_path / "p.onnx")
    policy, _ = random_residual_policy("O0")
    with pytest.raises(ValueError, match="ONNX only"):
        export_policy(policy, "torchscript", tmp_path / "p.pt")
    policy, _ = random_residual_policy("O0", expert="object")  # it reads which item it carries
    with pytest.raises(ValueError, match="expert 'object'"):
        export_policy(policy, "onnx", tmp_path / "p.onnx")
    assert not (tmp_path / "p.onnx").exists() and not (tmp_path / "p.pt").exists()


def test_residual_run_trains_and_its_policy_file_acts(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "--no-progress", "--out", str(run), "--residual", "--expert", "reach",
                 *[f"--{k.replace('_', '-')}={v}" for k, v in SMALL.items()]]) == 0  # fmt: skip
    policy = TrainedPolicy.from_file(run / "policy.pt")
    assert policy.residual and policy.expert is not None
    torch.manual_seed(0)
    episode = run_episode(make_env(make_config(residual=True)), policy, 5)
    assert episode.length > 0
    # The run exports for a controller (ONNX, the expert's rule in its metadata); TorchScript is refused in a line.
    assert main(["export", str(run), "--format", "onnx", "--out", str(tmp_path / "c.onnx")]) == 0
    from prosthetic_grasp.runtime import GraspController

    rule = GraspController(tmp_path / "c.onnx").residual["expert"]
    assert rule == {k: getattr(make_expert("reach"), k) for k in rule}
    capsys.readouterr()
    assert main(["export", str(run), "--format", "torchscript", "--out", str(tmp_path / "c.pt")]) == 2
    err = capsys.readouterr().err.strip()
    assert "ONNX only" in err and len(err.splitlines()) == 1 and not (tmp_path / "c.pt").exists()


def test_residual_with_a_recorded_dataset_is_refused():
    with pytest.raises(ConfigError, match="residual learns a correction to the live expert"):
        make_config(residual=True, expert_dataset="demos.h5")


def test_a_config_saved_before_residual_existed_stays_plain_though_its_preset_took_it_up():
    old = make_config(preset="human").as_dict()
    del old["residual"]
    assert make_config(preset="human").residual and not TrainConfig.from_dict(old).residual


def test_a_study_started_before_a_preset_changed_is_not_mixed_with_new_trials(tmp_path):
    from prosthetic_grasp.experiments.studies.human_loso import make_trials
    from prosthetic_grasp.experiments.studies.sweeps import check_trained_trials, trial_config, trial_dir

    trials = make_trials(["01", "02"], seeds=1)
    base = {"preset": "human"}
    check_trained_trials(tmp_path, trials, base)  # nothing trained yet
    saved = trial_config(trials[0], base).as_dict()
    trial_dir(tmp_path, trials[0]).mkdir(parents=True)
    (trial_dir(tmp_path, trials[0]) / "config.json").write_text(json.dumps(saved))
    check_trained_trials(tmp_path, trials, base)  # the same settings: it continues
    del saved["residual"]  # as written before the option existed: a plain run
    (trial_dir(tmp_path, trials[0]) / "config.json").write_text(json.dumps(saved))
    with pytest.raises(ValueError, match="holdout-01-seed0 was trained with residual=False"):
        check_trained_trials(tmp_path, trials, base)


def test_the_per_object_study_of_a_residual_policy_shows_the_expert_it_corrects(tmp_path):
    from prosthetic_grasp.env.options import EnvOptions
    from prosthetic_grasp.experiments.studies.robustness import run_per_object

    policy, _ = random_residual_policy("O0")
    rows = run_per_object(tmp_path, policy, EnvOptions(objects="peach"), episodes=1)
    assert [r["policy"] for r in rows] == ["trained", "expert", "object expert", "reach expert"]
    alone = run_per_object(tmp_path / "alone", policy, EnvOptions(objects="peach"), episodes=1, baselines=False)
    assert [r["policy"] for r in alone] == ["trained"] and alone[0]["success_rate"] == rows[0]["success_rate"]
