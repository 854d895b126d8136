"""Touch: pressure sensors on the fingertips and the palm, read as a force-sensing resistor reads them."""

from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.hands import HANDS_DIR, HandError, load_hand
from prosthetic_grasp.env.observations import obs_set_size, sensed_size
from prosthetic_grasp.env.options import EnvOptionError, EnvOptions
from prosthetic_grasp.env.touch import (
    FSR_ACTUATION_FORCE,
    FSR_PART_TO_PART,
    FSR_REPEATABILITY,
    FSR_SATURATION_FORCE,
    fsr_response,
)
from prosthetic_grasp.expert.scripted_expert import make_expert

THREE = str(Path(__file__).parent / "data" / "three_finger" / "hand.toml")  # a hand that declares no touch sites


def test_the_fsr_reads_nothing_below_its_actuation_force_and_saturates_at_the_top_of_its_range():
    force = np.array([0.0, 0.5 * FSR_ACTUATION_FORCE, 2.0, 3 * FSR_SATURATION_FORCE])
    exact = fsr_response(force, np.ones(4), np.random.default_rng(0))
    assert exact[0] == exact[1] == 0.0
    assert abs(exact[2] / 2.0 - 1) <= 3 * FSR_REPEATABILITY
    assert abs(exact[3] / FSR_SATURATION_FORCE - 1) <= 3 * FSR_REPEATABILITY
    readings = np.array([fsr_response(np.array([2.0]), np.ones(1), np.random.default_rng(s))[0] for s in range(400)])
    assert 0.5 * FSR_REPEATABILITY < readings.std() / 2.0 < 1.5 * FSR_REPEATABILITY  # its repeatability, as noise


def _grasp(hand: str, expert: str, seed: int = 0) -> tuple[ProstheticGraspEnv, list[np.ndarray], list[np.ndarray]]:
    env = ProstheticGraspEnv(hand=hand, obs_extra="touch")
    policy = make_expert(expert)
    obs, info = env.reset(seed=seed)
    observations, forces = [obs], [env.scene.touch.contact_forces(env.data)]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        observations.append(obs)
        forces.append(env.scene.touch.contact_forces(env.data))
        done = terminated or truncated
    assert info["is_success"]
    return env, observations, forces


@pytest.mark.parametrize("hand,expert", [("ours", "paper"), ("authors", "open")])
def test_touch_readings_follow_the_contact_forces_of_a_grasp(hand, expert):
    env, observations, forces = _grasp(hand, expert)
    n = len(load_hand(hand).touch_sites)
    assert n == 6 and env.observation_space.shape == (obs_set_size("O0") + n,)
    readings, true = np.array([o[-n:] for o in observations]), np.array(forces)
    assert not readings[0].any()  # the hand starts in the air
    assert readings.max() > 1.0  # the grasp presses on some sensor
    felt = true >= FSR_ACTUATION_FORCE
    assert not readings[~felt].any()
    ratio = readings[felt] / np.minimum(true[felt], FSR_SATURATION_FORCE)
    spread = (1 + 3 * FSR_PART_TO_PART) * (1 + 3 * FSR_REPEATABILITY)
    assert ratio.min() >= (1 - 3 * FSR_PART_TO_PART) * (1 - 3 * FSR_REPEATABILITY) and ratio.max() <= spread


def test_the_sensors_change_no_physics_and_the_default_world_has_none():
    plain = ProstheticGraspEnv()
    assert plain.model.nsensor == 0 and plain.scene.touch is None
    _, with_touch, _ = _grasp("ours", "paper", seed=3)
    policy = make_expert("paper")
    obs, info = plain.reset(seed=3)
    for step, touched in enumerate(with_touch):
        np.testing.assert_array_equal(obs, touched[: len(obs)], err_msg=f"step {step}")
        if step < len(with_touch) - 1:
            obs, *_, info = plain.step(policy(obs, info))


def test_o6_senses_touch_after_the_hands_own_measurements():
    env = ProstheticGraspEnv(obs_set="O6", image_size=16)
    assert env.observation_space["sensed"].shape == (sensed_size(11, 6),) == (38,)
    obs, _ = env.reset(seed=0)
    assert obs["sensed"].shape == (38,) and not obs["sensed"][-6:].any()
    assert sensed_size(11) == 32  # a hand without touch sites: as before touch


def test_touch_asked_of_a_hand_without_sites_or_a_site_the_model_lacks_is_one_line(tmp_path):
    with pytest.raises(EnvOptionError, match="declares no touch_sites") as err:
        EnvOptions(hand=THREE, obs_extra="touch")
    assert err.value.option == "obs_extra"
    proc = run_cli("rollout", "--hand", THREE, "--obs-extra", "touch", "--episodes", "1")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "declares no touch_sites" in proc.stderr and "Traceback" not in proc.stderr
    ours = HANDS_DIR / "ours"
    text = (ours / "hand.toml").read_text().replace('model = "hand.xml"', f'model = "{ours}/hand.xml"')
    (tmp_path / "hand.toml").write_text(text.replace('"palm_touch"', '"wrist_touch"'))
    with pytest.raises(HandError, match="no site named 'wrist_touch'"):
        load_hand(str(tmp_path / "hand.toml"))
    (tmp_path / "hand.toml").write_text(text.replace('"palm_touch"', '"index_touch"'))
    with pytest.raises(HandError, match="touch_sites names a site twice"):
        load_hand(str(tmp_path / "hand.toml"))


def test_hand_check_reports_the_touch_sites():
    proc = run_cli("hand", "check", "ours")
    assert proc.returncode == 0
    assert (
        "touch sites (6): index_touch, middle_touch, ring_touch, little_touch, thumb_touch, palm_touch" in proc.stdout
    )
    assert "O6 sensed 38" in proc.stdout


def test_a_student_distilled_before_touch_is_refused_in_one_line(tmp_path):
    import torch

    from prosthetic_grasp.agent.student import StudentPolicy

    old = StudentPolicy((64, 64, 3), 32, 1)  # a student of O6 as it was: 32 sensed values
    arch = {"image_shape": [64, 64, 3], "n_sensed": 32, "n_act": 1}
    payload = {"kind": "student", "config": {"env": EnvOptions(obs_set="O6").as_dict()}, "arch": arch,
               "student": old.state_dict()}  # fmt: skip
    run = tmp_path / "student"
    run.mkdir()
    torch.save(payload, run / "policy.pt")
    proc = run_cli("evaluate", str(run), "--episodes", "1")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "reads 32 sensed values; O6 on hand 'ours' now gives 38 (touch sensing added 6" in proc.stderr
