"""Observation options beyond the paper's sets: obs_history (past frames of the set, in simulation and on a
controller) and obs_extra (elements appended to the set, e.g. the object's size)."""

import numpy as np
import pytest
from conftest import random_residual_policy

from prosthetic_grasp.cli import main
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.experiments.deployment.export import export_policy
from prosthetic_grasp.experiments.training.trainer import make_env
from prosthetic_grasp.expert import ScriptedExpert


def test_the_stacked_frames_are_the_single_frame_worlds_past_observations():
    plain = ProstheticGraspEnv(randomization={"obs_noise": [0.01, 0.01]})
    stacked = ProstheticGraspEnv(obs_history=3, obs_history_step=2, randomization={"obs_noise": [0.01, 0.01]})
    n = plain.observation_space.shape[0]
    assert stacked.observation_space.shape == (3 * n,)
    assert np.array_equal(stacked.observation_space.low, np.tile(plain.observation_space.low, 3))
    expert = ScriptedExpert()
    for seed in (2, 9):
        frame, info = plain.reset(seed=seed)
        obs, _ = stacked.reset(seed=seed)
        past = [frame]
        # at reset the history is the first frame, as if the hand had rested there
        assert all(np.array_equal(obs[i * n : (i + 1) * n], frame) for i in range(3))
        done = False
        while not done:
            action = expert(frame, info)
            frame, _, terminated, truncated, info = plain.step(action)
            obs, *_ = stacked.step(action)
            past.append(frame)
            for i in range(3):  # newest first, two control steps apart
                assert np.array_equal(obs[i * n : (i + 1) * n], past[max(0, len(past) - 1 - 2 * i)])
            done = terminated or truncated
        assert len(past) > 100  # a whole episode, noise included, was compared


@pytest.mark.parametrize("argv, message", [
    (["--obs-history", "0"], "obs_history=0 must be in [1, 16]"),
    (["--obs-history-step", "3"], "obs_history_step=3 needs obs_history > 1"),
    (["--obs-history", "2", "--obs-set", "O6"], "obs_set=O6 is the palm camera"),
    (["--obs-extra", "object_colour"], "unknown obs_extra element 'object_colour'; choose from object_size"),
    (["--obs-extra", "object_size,object_size"], "names an element twice"),
    (["--obs-extra", "object_size", "--obs-set", "O6"], "obs_set=O6 is the palm camera"),
    (["--object-size-error", "0.1"], "object_size_error=0.1 blurs obs_extra object_size: add --obs-extra"),
    (["--obs-extra", "object_size", "--object-size-error", "0.5"], "object_size_error=0.5 must be in [0, 0.3]"),
])  # fmt: skip
def test_a_history_that_cannot_work_is_refused_in_one_line(argv, message, capsys, tmp_path):
    assert main(["train", "--episodes", "1", "--out", str(tmp_path / "run"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "run").exists()


def test_an_exported_history_policy_keeps_the_history_on_the_controller(tmp_path):
    from prosthetic_grasp.runtime import GraspController

    policy, config = random_residual_policy(obs_history=4, obs_history_step=3)
    env = make_env(config)
    controller = GraspController(export_policy(policy, "onnx", tmp_path / "history.onnx"), backend="numpy")
    assert (controller.frames, controller.n_frame, controller.n_obs) == (4, 52, 208)
    ours, reference = [], []
    for seed in (4, 5):
        obs, info = env.reset(seed=seed)
        controller.reset()  # a reach begins: the history empties and the expert's reference is unset
        done = False
        while not done:
            action = policy(obs, info)
            ours.append(controller(obs[:52]))  # the controller is fed the present frame only
            reference.append(action)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
    assert np.abs(np.array(ours) - np.array(reference)).max() < 1e-5
    assert np.ptp(np.array(reference)) > 0.1  # varied commands, not a constant
    with pytest.raises(ValueError, match="must be a vector of 52 values"):
        controller(obs)
    with pytest.raises(ValueError, match="NaN"):
        controller(np.full(52, np.nan))
    assert controller(obs[:52]).shape == (1,)  # the refused NaN frame did not enter the history


def test_object_size_is_the_placed_items_width_and_height_after_the_set():
    from prosthetic_grasp.env.catalogue import CATALOGUE

    plain = ProstheticGraspEnv(objects="plum,apple,cracker_box,paper_cylinder")
    sized = ProstheticGraspEnv(objects="plum,apple,cracker_box,paper_cylinder", obs_extra="object_size", obs_set="O3")
    assert sized.observation_space.shape == (6,)
    sized = ProstheticGraspEnv(objects="plum,apple,cracker_box,paper_cylinder", obs_extra="object_size")
    assert sized.observation_space.shape == (54,)
    sizes = {}
    for seed in range(12):
        frame, info = plain.reset(seed=seed)
        obs, _ = sized.reset(seed=seed)
        assert np.array_equal(obs[:52], frame)  # the set itself is untouched
        obs, *_ = sized.step(np.array([0.5], dtype=np.float32))
        sizes[info["world"]["object"]] = tuple(obs[52:])
    assert set(sizes) == {"plum", "apple", "cracker_box", "paper_cylinder"}
    for name in ("plum", "apple"):  # a sphere: its radius and diameter
        diameter = CATALOGUE[name].size[0]
        assert sizes[name] == pytest.approx((diameter / 2, diameter))
    assert sizes["cracker_box"][1] == pytest.approx(CATALOGUE["cracker_box"].size[2])
    assert sizes["paper_cylinder"] == pytest.approx((0.025, 0.25))  # the paper's cylinder: 2.5 cm, 25 cm tall


def test_object_size_as_an_estimate_errs_once_an_episode_and_nowhere_else():
    items = "plum,apple,cracker_box,paper_cylinder"
    exact = ProstheticGraspEnv(objects=items, obs_extra="object_size")
    estimated = ProstheticGraspEnv(objects=items, obs_extra="object_size", object_size_error=0.1)
    ratios = []
    for seed in range(8):
        truth, _ = exact.reset(seed=seed)
        obs, _ = estimated.reset(seed=seed)
        assert np.array_equal(obs[:52], truth[:52])  # the same world and set: only the size's reading differs
        ratio = obs[52:] / truth[52:]
        for _ in range(5):
            truth, *_ = exact.step(np.array([0.5], dtype=np.float32))
            obs, *_ = estimated.step(np.array([0.5], dtype=np.float32))
            assert np.array_equal(obs[:52], truth[:52])
            assert obs[52:] / truth[52:] == pytest.approx(ratio)  # the estimate's error lasts the episode
        ratios.append(ratio)
    errors = np.abs(np.array(ratios) - 1)
    assert errors.max() <= 0.3 + 1e-6 and errors.min() > 0 and len({tuple(r) for r in ratios}) == 8
