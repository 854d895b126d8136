"""Observation set O6: the palm camera's image and what the hand itself senses, nothing privileged."""

from __future__ import annotations

import pickle

import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from prosthetic_grasp.env import rendering
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.observations import SENSED_SIZE, SENSED_SIZES
from prosthetic_grasp.env.options import EnvOptionError
from prosthetic_grasp.env.randomization import APPEARANCE, PRESETS


def test_o6_is_a_dict_of_image_and_sensed_that_passes_the_gymnasium_checker():
    env = ProstheticGraspEnv(obs_set="O6")
    assert set(env.observation_space.spaces) == {"image", "sensed"}
    assert env.observation_space["image"].shape == (64, 64, 3)
    assert env.observation_space["image"].dtype == np.uint8
    assert env.observation_space["sensed"].shape == (SENSED_SIZE + 6,) == (38,)  # and a reading per touch site
    assert sum(SENSED_SIZES.values()) == 32
    check_env(ProstheticGraspEnv(obs_set="O6"), skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert obs["image"].std() > 5  # the camera sees a scene, not a blank


@pytest.mark.parametrize(("channels", "n"), [("rgb", 3), ("depth", 1), ("rgbd", 4)])
def test_image_channels_and_size(channels, n):
    env = ProstheticGraspEnv(obs_set="O6", image_channels=channels, image_size=24)
    obs, _ = env.reset(seed=1)
    assert obs["image"].shape == (24, 24, n)
    if channels != "rgb":  # depth: near things dark, the far table bright, clipped at DEPTH_RANGE
        depth = obs["image"][..., -1]
        assert depth.min() < 128 < depth.max()


def test_sensed_holds_nothing_of_the_object():
    """Moving the object changes the image and no element of `sensed`; the state sets see it."""
    a, b = ProstheticGraspEnv(obs_set="O6"), ProstheticGraspEnv(obs_set="O6")
    obs_a, _ = a.reset(seed=3)
    b.reset(seed=3)
    qadr = b.model.jnt_qposadr[b.model.joint("object_free").id]
    b.data.qpos[qadr : qadr + 3] += (0.03, -0.02, 0.0)
    b.data.qpos[qadr + 3 : qadr + 7] = (0.96, 0.0, 0.0, 0.28)
    mujoco.mj_forward(b.model, b.data)
    obs_b, _ = b._observe(0.0)
    np.testing.assert_array_equal(obs_a["sensed"], obs_b["sensed"])
    assert not np.array_equal(obs_a["image"], obs_b["image"])
    assert not np.array_equal(a.state_observation("O0"), b.state_observation("O0"))


def test_sensed_reads_the_hand():
    env = ProstheticGraspEnv(obs_set="O6")
    obs, _ = env.reset(seed=0)
    s = obs["sensed"]
    np.testing.assert_allclose(s[:11], env.state_observation("O2")[:11])  # the joint angles
    np.testing.assert_allclose(np.linalg.norm(s[28:31]), 1.0)  # gravity is a unit vector
    assert s[SENSED_SIZE - 1] == pytest.approx(env.closure())
    assert not s[SENSED_SIZE:].any()  # six touch sensors, nothing touched yet
    for _ in range(20):
        obs, *_ = env.step(np.array([-1.0]))
    assert np.linalg.norm(obs["sensed"][22:25]) > 0.01  # the reach moves the hand: the IMU feels it


def test_state_sets_read_as_before():
    """state_observation of a set equals what an environment of that set observes."""
    o0 = ProstheticGraspEnv(obs_set="O0")
    o6 = ProstheticGraspEnv(obs_set="O6")
    obs, _ = o0.reset(seed=5)
    o6.reset(seed=5)
    np.testing.assert_array_equal(obs, o6.state_observation("O0"))
    np.testing.assert_array_equal(obs, o0.state_observation("O0"))
    with pytest.raises(ValueError, match="state set"):
        o0.state_observation("O6")


def test_camera_randomization_changes_the_image_not_the_physics():
    plain = ProstheticGraspEnv(obs_set="O6")
    varied = ProstheticGraspEnv(obs_set="O6", randomization="camera")
    assert set(PRESETS["camera"]) <= set(APPEARANCE)
    images = []
    for env in (plain, varied):
        obs, _ = env.reset(seed=7)
        for _ in range(30):
            obs, *_ = env.step(np.array([-0.5]))
        images.append(obs["image"].astype(int))
    np.testing.assert_array_equal(plain.data.qpos, varied.data.qpos)
    assert np.abs(images[0] - images[1]).mean() > 2
    patterned = ProstheticGraspEnv(obs_set="O6", randomization={"table_pattern": [2.0, 2.0]})
    obs, _ = patterned.reset(seed=7)
    plain_obs, _ = plain.reset(seed=7)
    assert not np.array_equal(obs["image"], plain_obs["image"])  # the table's squares look larger
    # A later reset without camera draws gives the scene its own look back.
    tinted = ProstheticGraspEnv(obs_set="O6", randomization={"object_color": [0.0, 0.1], "table_pattern": [3, 5]})
    tinted.reset(seed=1)
    tinted.randomization = ProstheticGraspEnv().randomization
    tinted.reset(seed=1)
    np.testing.assert_array_equal(tinted.model.mat_rgba, plain.model.mat_rgba)
    np.testing.assert_array_equal(tinted.model.mat_texrepeat, plain.model.mat_texrepeat)


def test_o6_episode_continues_exactly_after_pickling():
    env = ProstheticGraspEnv(obs_set="O6", randomization="camera")
    env.reset(seed=2)
    for _ in range(10):
        env.step(np.array([-1.0]))
    copy = pickle.loads(pickle.dumps(env))
    for _ in range(5):
        a, *_ = env.step(np.array([0.3]))
        b, *_ = copy.step(np.array([0.3]))
    np.testing.assert_array_equal(a["sensed"], b["sensed"])
    np.testing.assert_array_equal(a["image"], b["image"])


@pytest.mark.parametrize(("value", "match"), [(0, r"image_size=0 must be in \[8, 512\] px"),
                                              (32.5, "image_size=32.5 must be a whole number")])  # fmt: skip
def test_bad_image_size_is_one_line(value, match):
    with pytest.raises(EnvOptionError, match=match):
        ProstheticGraspEnv(obs_set="O6", image_size=value)


def test_o6_without_opengl_names_the_missing_libraries(monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(rendering, "has_display", lambda: False)
    monkeypatch.setattr(rendering, "headless_backend", lambda: None)
    with pytest.raises(ValueError, match="libEGL nor libOSMesa"):
        ProstheticGraspEnv(obs_set="O6")
    ProstheticGraspEnv(obs_set="O0")  # the state sets need no renderer


def test_stable_baselines3_multi_input_policy_runs_on_o6():
    sb3 = pytest.importorskip("stable_baselines3")
    env = ProstheticGraspEnv(obs_set="O6")  # (SB3's NatureCNN needs at least 36 px)
    model = sb3.SAC("MultiInputPolicy", env, buffer_size=200, learning_starts=10, batch_size=8, seed=0)
    model.set_logger(sb3.common.logger.Logger(None, []))  # (SB3's default logger leaves a SB3-<date> folder in /tmp)
    model.learn(20)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (1,)


def test_camera_families_join_the_grid_of_a_camera_policy_only():
    from prosthetic_grasp.env.randomization import DomainRandomization
    from prosthetic_grasp.experiments.studies.robustness import CAMERA_FAMILIES, GRID, check_families, families_for

    assert not set(CAMERA_FAMILIES) & set(families_for("min_jerk", "O0"))
    assert set(CAMERA_FAMILIES) <= set(families_for("min_jerk", "O6"))
    assert set(CAMERA_FAMILIES) <= set(families_for("human", "O6"))
    with pytest.raises(ValueError, match="observation set O0"):
        check_families(["lighting"], "min_jerk", "O0")
    for family in CAMERA_FAMILIES:
        for _, settings in GRID[family]:
            assert set(DomainRandomization(**settings).enabled) <= set(APPEARANCE)


def test_train_sends_o6_to_distill(tmp_path, capsys):
    from prosthetic_grasp.cli import main

    assert main(["train", "--obs-set", "O6", "--out", str(tmp_path / "run")]) == 2
    assert "prosthetic-grasp distill" in capsys.readouterr().err
