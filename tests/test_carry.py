"""The compliant carry (env/carry.py): a human arm's impedance about the recorded wrist pose."""

from __future__ import annotations

import pickle

import mujoco
import numpy as np
import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.options import EnvOptionError, EnvOptions
from prosthetic_grasp.env.transport import PathTransport
from prosthetic_grasp.expert import ScriptedExpert

COMPLIANT = dict(transport="human", carry="compliant")


def _tracking_errors(env: ProstheticGraspEnv, seed: int) -> tuple[list[float], list[float]]:
    """Palm-to-wrist distance (m) and angle (rad) at every step of an episode with nothing in the way."""
    env.reset(seed=seed)
    obj = env.scene.obj_qadr
    env.data.qpos[obj : obj + 3] = (2.0, 2.0, env._rest_height)  # the object out of the way
    mujoco.mj_forward(env.model, env.data)
    distances, angles = [], []
    for _ in range(env.episode_steps):
        *_, terminated, truncated, _ = env.step(np.array([-1.0]))
        d, root, wrist = env.data, env.scene.hand_body, env.scene.mocap_id
        distances.append(float(np.linalg.norm(d.xpos[root] - d.mocap_pos[wrist])))
        angles.append(2 * float(np.arccos(min(1.0, abs(float(d.xquat[root] @ d.mocap_quat[wrist]))))))
        if terminated or truncated:
            break
    return distances, angles


def test_unobstructed_the_palm_follows_the_recorded_wrist():
    """Within 2 cm and 8 degrees at every step, 3 mm on average, over 8 recorded reaches (the rigid weld's
    own lag is up to 1 cm, 1.6 mm on average)."""
    env = ProstheticGraspEnv(**COMPLIANT)
    distances, angles = [], []
    for seed in range(8):
        d, a = _tracking_errors(env, seed)
        distances += d
        angles += a
    assert max(distances) < 0.02 and np.mean(distances) < 0.003
    assert np.degrees(max(angles)) < 8.0


@pytest.mark.parametrize("limit", [30.0, 10.0])
def test_pushed_into_the_table_the_contact_force_stays_under_the_limit(limit):
    """The wrist goes 15 cm down, 5 cm into the table, at 5 cm/s: the compliant hand stops on the table and
    presses no harder than its force limit (its weight is held by the arm); the rigid weld presses kN."""
    forces = {}
    for carry, extra in (("compliant", {"carry_force_limit": limit}), ("rigid", {})):
        env = ProstheticGraspEnv(carry=carry, **extra)
        env.reset(seed=0)
        start = env.data.mocap_pos[env.scene.mocap_id].copy()
        path = np.repeat(start[None], 151, axis=0)
        path[:, 2] = np.linspace(start[2], -0.05, 151)
        env.transport = PathTransport(path, np.tile(env.data.mocap_quat[env.scene.mocap_id], (151, 1)))
        pushes = []
        for _ in range(200):
            env.step(np.array([-1.0]))
            pushes.append(env.table_force())
        forces[carry] = pushes
        if carry == "compliant":
            assert env.data.xpos[env.scene.hand_body][2] > 0.04  # resting on the table, not through it
    assert max(forces["compliant"]) <= limit * 1.02
    assert forces["compliant"][-1] > 0.8 * limit  # it does push: the limit, not the spring, bounds it
    assert min(forces["rigid"][-20:]) > 10 * limit


def test_the_expert_grasps_with_the_compliant_carry_and_a_pickle_continues_it_exactly():
    env = ProstheticGraspEnv(**COMPLIANT, reach_ids="02_fl_03")
    expert = ScriptedExpert()
    obs, info = env.reset(seed=3)
    for _ in range(60):
        obs, reward, terminated, truncated, info = env.step(expert(obs, info))
    copy = pickle.loads(pickle.dumps(env))
    again = copy.step(expert(obs, info))[0]
    np.testing.assert_array_equal(again, env.step(expert(obs, info))[0])
    obs, info = env.reset(seed=3)
    done, total = False, 0.0
    while not done:
        obs, reward, terminated, truncated, info = env.step(expert(obs, info))
        total += reward
        done = terminated or truncated
    assert info["is_success"] and total > 20


def test_the_rigid_carry_is_the_default_and_unchanged():
    assert EnvOptions().carry == "rigid" and EnvOptions().arm_impedance() is None
    rigid, default = ProstheticGraspEnv(carry="rigid"), ProstheticGraspEnv()
    assert rigid.model.nu == default.model.nu and default.model.eq_active0.all()
    expert = ScriptedExpert()
    (a, ia), (b, ib) = rigid.reset(seed=4), default.reset(seed=4)
    for _ in range(100):
        a, *_, ia = rigid.step(expert(a, ia))
        b, *_, ib = default.step(expert(b, ib))
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    "settings,needle",
    [
        ({"carry": "soft"}, "unknown carry 'soft'; choose one of rigid, compliant"),
        ({"carry": "compliant", "carry_stiffness": 0.0}, "carry_stiffness=0.0 must be a finite number > 0 N/m"),
        ({"carry": "compliant", "carry_damping": float("nan")}, "carry_damping=nan must be a finite number"),
        ({"carry": "compliant", "carry_force_limit": -5.0}, "carry_force_limit=-5.0 must be a finite number > 0 N"),
        ({"carry": "compliant", "carry_torque_limit": float("inf")}, "carry_torque_limit=inf must be a finite"),
        ({"carry_stiffness": 500.0}, "carry_stiffness needs carry='compliant'"),
    ],
)
def test_bad_carry_settings_are_refused_in_one_line(settings, needle):
    with pytest.raises(EnvOptionError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        EnvOptions(**settings)


def test_a_bad_carry_flag_is_one_line_exit_2(capsys):
    assert main(["rollout", "--episodes", "1", "--carry", "soft"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "unknown carry 'soft'; choose one of rigid, compliant" in err
    assert main(["rollout", "--episodes", "1", "--carry", "compliant", "--carry-stiffness", "-1"]) == 2
    assert "--carry-stiffness" in capsys.readouterr().err
