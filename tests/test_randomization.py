"""Domain randomization: each option changes the sampled world and nothing else; bad ranges are refused."""

import numpy as np
import pytest

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.randomization import DomainRandomization
from prosthetic_grasp.env.transport import MinimumJerkTransport, rollout_positions

OPTIONS = {
    "object_radius": ((0.015, 0.04), {"object", "path"}),  # the palm stops at the same gap from the surface
    "object_height": ((0.1, 0.4), {"object", "path"}),  # the grasp height follows the object's height
    "object_mass": ((0.1, 2.0), {"object"}),
    "object_friction": ((0.2, 0.6), {"object"}),
    "object_shapes": (("box", "capsule"), {"object"}),
    "transport_duration": ((4.0, 8.0), {"path"}),
    "speed_profile": ((0.5, 2.0), {"path"}),
    "lateral_offset": ((-0.05, 0.05), {"path"}),
    "tremor_amplitude": ((0.002, 0.01), {"path"}),
    "obs_noise": ((0.01, 0.05), {"sensing"}),
    "obs_delay": ((1, 4), {"sensing"}),
    "actuator_strength": ((0.5, 2.0), {"actuators"}),
}


def fingerprint(env: ProstheticGraspEnv, seed: int) -> dict:
    """What a reset sampled: the object, the actuators, the hand path and the sensing."""
    obs, info = env.reset(seed=seed)
    m, g, b = env.model, env.scene.object_geom, env.scene.object_body
    transport = env.transport
    path = rollout_positions(transport) if isinstance(transport, MinimumJerkTransport) else transport.positions
    return {
        "object": np.concatenate([[m.geom_type[g]], m.geom_size[g], [m.body_mass[b]], m.body_inertia[b],
                                  m.geom_friction[g], env.data.qpos[env.scene.obj_qadr: env.scene.obj_qadr + 7]]),
        "actuators": np.concatenate([m.actuator_gainprm[env.scene.act_slice, 0],
                                     m.actuator_forcerange[env.scene.act_slice].ravel()]),
        "path": path.copy(),
        "sensing": np.array([env.world["obs_noise"] or 0.0, env.world["obs_delay"] or 0]),
    }  # fmt: skip


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(a, b)


@pytest.mark.parametrize("name", list(OPTIONS))
def test_each_option_changes_only_what_it_names(name):
    value, changes = OPTIONS[name]
    plain, varied = ProstheticGraspEnv(), ProstheticGraspEnv(randomization={name: value})
    differs = set()
    for seed in range(3):
        a, b = fingerprint(plain, seed), fingerprint(varied, seed)
        differs |= {k for k in a if not _same(a[k], b[k])}
        assert {k: v for k, v in varied.world.items() if v is not None}.keys() == {name}
    assert differs == changes, f"{name} changed {differs}, expected {changes}"
    # Seeded: the same seed draws the same world, another seed another one.
    assert _same(fingerprint(varied, 5)["path"], fingerprint(varied, 5)["path"])
    first, again = (str(varied.reset(seed=5)[1]["world"][name]) for _ in range(2))
    assert first == again and len({str(varied.reset(seed=s)[1]["world"][name]) for s in range(6, 14)}) > 1


def test_no_randomization_is_the_papers_world():
    a, b = ProstheticGraspEnv(), ProstheticGraspEnv(randomization=DomainRandomization())
    for env in (a, b):
        env.reset(seed=11)
    for _ in range(60):
        oa, *_ = a.step(np.array([0.2]))
        ob, *_ = b.step(np.array([0.2]))
    assert np.array_equal(oa, ob)


def test_observation_delay_shows_what_was_sensed_earlier():
    clean, late = ProstheticGraspEnv(), ProstheticGraspEnv(randomization={"obs_delay": (3, 3)})
    seen_clean, seen_late = [clean.reset(seed=2)[0]], [late.reset(seed=2)[0]]
    for k in range(40):
        action = np.array([np.sin(k / 5)])
        o_c, _, _, _, i_c = clean.step(action)
        o_l, _, _, _, i_l = late.step(action)
        seen_clean.append(o_c)
        seen_late.append(o_l)
        assert i_l["object_height"] == i_c["object_height"]  # the world itself is not delayed
    for t in range(3, 41):
        assert np.array_equal(seen_late[t], seen_clean[t - 3])


def test_observation_noise_has_the_drawn_spread():
    clean, noisy = ProstheticGraspEnv(), ProstheticGraspEnv(randomization={"obs_noise": (0.02, 0.02)})
    oc, ic = clean.reset(seed=4)
    on, inn = noisy.reset(seed=4)
    diffs = [on - oc]
    for _ in range(50):
        oc, _, _, _, ic = clean.step(np.array([0.0]))
        on, _, _, _, inn = noisy.step(np.array([0.0]))
        diffs.append(on - oc)
    diffs = np.array(diffs)
    assert abs(diffs.mean()) < 0.002 and diffs.std() == pytest.approx(0.02, rel=0.1)
    assert inn["closure"] != ic["closure"] and inn["object_height"] == ic["object_height"]


def test_objects_stand_on_the_table_at_reset():
    env = ProstheticGraspEnv(
        randomization={"object_shapes": ("box", "sphere", "capsule"), "object_radius": (0.02, 0.04)}
    )
    for seed in range(12):
        env.reset(seed=seed)
        for _ in range(5):
            _, _, terminated, _, info = env.step(np.array([-1.0]))
        assert not terminated and abs(info["object_height"]) < 0.002, env.world


@pytest.mark.parametrize(
    "options,needle",
    [
        ({"object_mass": (2.0, 1.0)}, "low 2 > high 1"),
        ({"object_mass": (-0.5, 1.0)}, "must lie within"),
        ({"object_friction": (-1.0, 0.5)}, "must lie within"),
        ({"object_shapes": ("cone",)}, "choose from cylinder, box, sphere, capsule"),
        ({"obs_delay": (0.5, 2)}, "whole numbers"),
        ({"wind": (0.0, 1.0)}, "unknown randomization option 'wind'"),
        ({"object_radius": 0.03}, "must be a (low, high) pair"),
    ],
)
def test_bad_ranges_are_refused(options, needle):
    with pytest.raises(ValueError) as err:
        ProstheticGraspEnv(randomization=options)
    assert needle in str(err.value)


def test_reach_options_need_the_model_transport():
    with pytest.raises(ValueError, match="needs transport='min_jerk'"):
        ProstheticGraspEnv(transport="human", randomization={"transport_duration": (4.0, 8.0)})
    env = ProstheticGraspEnv(transport="human", randomization={"tremor_amplitude": (0.005, 0.005)})
    env.reset(seed=0)
    assert env.world["tremor_amplitude"]["amplitude"] == 0.005


@pytest.mark.parametrize(
    "value,needle",
    [
        ('{"object_mass": [-1, 1]}', "object_mass=(-1, 1) must lie within"),
        ('{"object_friction": [0.9, 0.2]}', "low 0.9 > high 0.2"),
        ("stormy", "neither a preset (moderate, camera) nor a JSON object"),
    ],
)
def test_train_refuses_a_bad_randomization_in_one_line(tmp_path, capsys, value, needle):
    from prosthetic_grasp.cli import main

    assert main(["train", "--randomization", value, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
    assert not (tmp_path / "run").exists()
