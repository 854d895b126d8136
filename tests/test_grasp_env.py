"""ProstheticGrasp-v0: API, spaces, determinism, reward, termination, rendering, pickling, bad input."""

import copy
import gzip
import pickle
import re
import warnings
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from conftest import rollout

import prosthetic_grasp  # noqa: F401  (registers the environment)
from prosthetic_grasp.env import scene_constants as sc
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.hands import load_hand
from prosthetic_grasp.env.observations import OBS_SETS, obs_set_size
from prosthetic_grasp.expert import ScriptedExpert

EXPECTED_SIZES = {"O0": 52, "O1": 49, "O2": 26, "O3": 4, "O4": 5, "O5": 2}
RANDOMIZED = ('{"object_shapes": ["box"], "object_mass": [0.2, 0.8], "actuator_strength": [0.6, 0.9], '
              '"obs_noise": [0.01, 0.01], "obs_delay": [2, 2], "tremor_amplitude": [0.002, 0.004]}')  # fmt: skip


@pytest.mark.parametrize("obs_set", list(OBS_SETS))
@pytest.mark.parametrize("action_mode", ["synergy", "fingers"])
def test_gymnasium_check_env_passes_with_warnings_as_errors(obs_set, action_mode):
    from gymnasium.utils.env_checker import check_env

    env = gym.make("ProstheticGrasp-v0", obs_set=obs_set, action_mode=action_mode, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_stable_baselines3_check_env_passes():
    from stable_baselines3.common.env_checker import check_env

    env = ProstheticGraspEnv()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, warn=True)


@pytest.mark.parametrize("obs_set,size", EXPECTED_SIZES.items())
def test_observation_sizes(obs_set, size):
    env = ProstheticGraspEnv(obs_set=obs_set)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (size,) == env.observation_space.shape
    assert obs_set_size(obs_set) == size
    obs, *_ = env.step(env.action_space.sample())
    assert obs.shape == (size,) and np.all(np.isfinite(obs))


def test_docstring_numbers_are_pinned():
    doc = ProstheticGraspEnv.__doc__
    for obs_set, size in EXPECTED_SIZES.items():
        assert re.search(rf"{obs_set} {size}\b", doc), f"docstring must state {obs_set} {size}"
    env = ProstheticGraspEnv()
    assert f"after {env.max_episode_steps} control steps" in doc
    assert "largest return of an episode is 43" in doc
    assert f"U({env.options.start_radius[0]:.2f}, {env.options.start_radius[1]:.2f})" in doc
    assert "0.5 cm" in doc and f"{env.options.drop_tolerance * 100:.1f} cm" == "0.5 cm"
    assert "12.5 cm" in doc and env.options.lift_threshold == pytest.approx(0.125)
    assert ProstheticGraspEnv(action_mode="fingers").action_space.shape == (5,)
    assert env.action_space.shape == (1,)


def test_episode_lasts_251_steps_and_obs_elements_are_what_they_say(env):
    obs, info = env.reset(seed=3)
    # position: 11 joint angles, hand pose, object pose; r_rel = object - palm centre.
    np.testing.assert_allclose(obs[11:14], env.data.site_xpos[env.scene.palm_site], atol=1e-9)
    np.testing.assert_allclose(obs[18:21], [0, 0, sc.OBJECT_REST_HEIGHT], atol=1e-6)
    np.testing.assert_allclose(obs[48:51], obs[18:21] - obs[11:14], atol=1e-9)
    assert obs[51] == pytest.approx(np.linalg.norm(obs[48:51]))
    assert info["closure"] == pytest.approx(load_hand("ours").initial_closure)
    assert info["normalized_distance"] == pytest.approx(1.0)
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(np.array([-1.0]))  # stay open: never touches the object
        assert not terminated
        steps += 1
    assert steps == env.max_episode_steps == 251


def test_same_seed_gives_identical_rollouts():
    a, b = ProstheticGraspEnv(), ProstheticGraspEnv()
    expert = ScriptedExpert()
    for env in (a, b):
        env.reset(seed=123)
    trajectories = []
    for env in (a, b):
        obs, info = env.reset(seed=123)
        traj = [obs]
        for _ in range(200):
            obs, _, term, trunc, info = env.step(expert(obs, info))
            traj.append(obs)
        trajectories.append(np.array(traj))
    np.testing.assert_array_equal(trajectories[0], trajectories[1])


def test_different_seeds_give_different_start_states(env):
    starts = np.array([env.reset(seed=s)[0] for s in range(20)])
    assert len({tuple(np.round(s, 9)) for s in starts}) == 20
    # Hand start positions spread over the sampled range of r.
    hand_xy = starts[:, 11:13] - starts[:, 18:20]
    dist = np.linalg.norm(hand_xy, axis=1)
    assert dist.min() >= 0.20 and dist.max() <= np.hypot(0.45, abs(load_hand("ours").grasp_offset[1])) + 1e-9
    assert dist.max() - dist.min() > 0.1


def test_no_start_touches_the_object():
    env = ProstheticGraspEnv(start_radius=(0.20, 0.20))  # the nearest starts of the paper's range
    for seed in range(30):
        env.reset(seed=seed)
        assert env.hand_object_contacts() == 0
        env.step(np.zeros(1))
        assert env.hand_object_contacts() == 0


def test_reward_counts_lifted_steps_and_success_needs_the_object_held(env):
    expert = ScriptedExpert()
    obs, info = env.reset(seed=1)
    total, lifted_steps, done = 0.0, 0, False
    while not done:
        obs, reward, term, trunc, info = env.step(expert(obs, info))
        assert reward in (0.0, 1.0)
        assert reward == float(info["object_height"] >= env.options.lift_threshold)
        total += reward
        lifted_steps += info["lifted"]
        done = term or trunc
    assert total == lifted_steps == info["episode_return"] > 0
    assert info["is_success"]


def test_knocking_the_object_over_terminates_without_success(env):
    total, info, steps, terminated = rollout(env, lambda o, i: np.ones(1), seed=0)  # always close
    assert terminated and steps < env.max_episode_steps
    assert info["object_height"] < -env.options.drop_tolerance
    assert total == 0 and not info["is_success"]


def test_reset_really_resets(env):
    first, _ = env.reset(seed=7)
    rollout(env, lambda o, i: np.ones(1), seed=8)
    again, info = env.reset(seed=7)
    np.testing.assert_array_equal(first, again)
    assert info["episode_return"] == 0 and info["time"] == 0


def test_info_has_the_documented_fields(env):
    _, info = env.reset(seed=0)
    for key in ("object_height", "closure", "distance", "normalized_distance", "is_success"):
        assert key in info
    assert info["distance"] > 0.19


def test_rendering_gives_a_non_blank_image():
    env = ProstheticGraspEnv(render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 10  # not one flat colour
    env.close()


@pytest.mark.parametrize("randomization", ["", RANDOMIZED])
def test_env_pickles_by_its_state_and_a_copy_steps_identically(randomization):
    env = ProstheticGraspEnv(randomization=randomization)
    expert = ScriptedExpert()
    obs, info = env.reset(seed=5)
    for _ in range(140):
        obs, _, _, _, info = env.step(expert(obs, info))
    data = pickle.dumps(env)
    assert len(data) < 300_000  # the state, not the compiled model and its arena (several MB)
    clone = pickle.loads(data)
    deep = copy.deepcopy(env)
    assert clone.model is not env.model and clone.data is not env.data
    for _ in range(80):  # through the contact, the grasp and the lift
        action = expert(obs, info)
        obs, r, term, trunc, info = env.step(action)
        for other in (clone, deep):
            o2, r2, t2, tr2, i2 = other.step(action)
            np.testing.assert_array_equal(obs, o2)
            assert (r, term, trunc) == (r2, t2, tr2)
            assert i2["closure"] == info["closure"]
    np.testing.assert_array_equal(env.data.qpos, clone.data.qpos)
    np.testing.assert_array_equal(env.model.body_mass, clone.model.body_mass)  # the episode's draws re-applied


def test_model_parts_are_all_named_and_sized_as_the_constants_say():
    m = ProstheticGraspEnv().model
    for kind, count in (("body", m.nbody), ("joint", m.njnt), ("geom", m.ngeom), ("site", m.nsite), ("actuator", m.nu)):
        for i in range(count):
            name = getattr(m, kind)(i).name
            assert name or (kind == "body" and i == 0), f"unnamed {kind} {i}"
    hinges = [m.joint(i).name for i in range(m.njnt) if m.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
    assert tuple(hinges) == load_hand("ours").joints
    assert m.opt.timestep == sc.PHYSICS_TIMESTEP
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON and m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    obj = m.body(sc.OBJECT_BODY)
    assert obj.mass[0] == pytest.approx(1000 * np.pi * 0.025**2 * 0.25, rel=1e-6)
    for name, lo, hi in (
        ("index_proximal", 0, 1.57),
        ("thumb_rotation", 0, 1.05),
        ("thumb_proximal", -0.57, 0),
        ("thumb_distal", -1.14, 0),
    ):
        np.testing.assert_allclose(m.joint(name).range, [lo, hi])


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(obs_set="O9"), "obs_set 'O9'.*O0, O1"),
        (dict(action_mode="wrist"), "action_mode 'wrist'.*synergy, fingers"),
        (dict(render_mode="human"), "render_mode 'human'"),
        (dict(lift_threshold=-1.0), "lift_threshold"),
        (dict(start_radius=(0.4, 0.3)), "start_radius"),
        (dict(transport_duration=float("nan")), "transport_duration"),
        (dict(camera="side"), "camera 'side'"),
    ],
)
def test_bad_options_raise_value_error_naming_them(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ProstheticGraspEnv(**kwargs)


@pytest.mark.parametrize("action", [np.array([np.nan]), np.array([np.inf]), np.zeros(2), np.zeros((1, 1))])
def test_bad_actions_raise(env, action):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must"):
        env.step(action)


def test_out_of_range_actions_are_clipped_like_the_bounds(env):
    env.reset(seed=0)
    a = env.step(np.array([5.0]))[0]
    env.reset(seed=0)
    b = env.step(np.array([1.0]))[0]
    np.testing.assert_array_equal(a, b)


def test_physics_divergence_raises_a_named_error(env):
    from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError

    env.reset(seed=0)
    env.data.qvel[:] = 1e12
    with pytest.raises(PhysicsDivergenceError):
        for _ in range(5):
            env.step(np.zeros(1))


def test_the_palm_camera_looks_at_the_object_and_changes_no_physics():
    """The camera in the palm sees the cylinder ahead at the start and filling its view at the grasp."""
    from prosthetic_grasp.expert import ScriptedExpert

    plain, watched = ProstheticGraspEnv(), ProstheticGraspEnv(render_mode="rgb_array", camera="palm", width=64,
                                                              height=48)  # fmt: skip
    expert = ScriptedExpert()
    (obs_a, info_a), (obs_b, info_b) = plain.reset(seed=5), watched.reset(seed=5)
    reddish = lambda img: float(np.mean((img[..., 0] > 1.5 * img[..., 2]) & (img[..., 0] > 60)))  # noqa: E731
    first = watched.render()
    assert first.shape == (48, 64, 3) and 0.0 < reddish(first) < 0.5  # the cylinder is ahead, not yet close
    for _ in range(140):  # to the end of the approach; rendering between steps changes nothing
        obs_a, *_, info_a = plain.step(expert(obs_a, info_a))
        obs_b, *_, info_b = watched.step(expert(obs_b, info_b))
        watched.render()
    np.testing.assert_array_equal(obs_a, obs_b)
    assert reddish(watched.render()) > 0.8
    with pytest.raises(ValueError, match="unknown camera 'wrist'; the scene has overview, top, palm"):
        ProstheticGraspEnv(camera="wrist")


def test_a_pickle_from_before_the_camera_families_continues():
    env = ProstheticGraspEnv()
    obs, info = env.reset(seed=5)
    state = pickle.loads(pickle.dumps(env.__getstate__()))  # a copy: nothing shared with env
    for name in ("light_intensity", "object_color", "table_color", "image_noise", "camera_shift", "camera_tilt"):
        del state["world"][name]  # a 0.4 trial checkpoint's environment had no such draws
    old = ProstheticGraspEnv.__new__(ProstheticGraspEnv)
    old.__setstate__(state)
    action = ScriptedExpert()(obs, info)
    np.testing.assert_array_equal(old.step(action)[0], env.step(action)[0])


PICKLES_0_4 = Path(__file__).parent / "data" / "env_pickles_0.4.pkl.gz"
"""Environments pickled by 0.4 (commit 901d2c1, before the scene and the sensing had modules of their own) during an
episode (reset seed 5) of the paper's world, 60 expert steps in, and of the prosthesis world, 90 steps in, with the
40 and 60 observations the same environment went on to give (the prosthesis hand touches the object from step 102):
{"paper" | "prosthesis": {"state", "obs", "info", "next_observations", "world"}}."""


def _continued(env, world: dict, obs, info, steps: int) -> np.ndarray:
    expert = ScriptedExpert.preset("reach") if world else ScriptedExpert()
    observations = []
    for _ in range(steps):
        obs, _, _, _, info = env.step(expert(obs, info))
        observations.append(np.asarray(obs))
    return np.array(observations)


@pytest.mark.parametrize("name", ["paper", "prosthesis"])
def test_a_pickle_of_0_4_continues_exactly(name):
    """The prosthesis world's touch sensors keep their drawn parts (0.4 itself lost them on unpickling)."""
    saved = pickle.loads(gzip.decompress(PICKLES_0_4.read_bytes()))[name]
    env = ProstheticGraspEnv.__new__(ProstheticGraspEnv)
    env.__setstate__(pickle.loads(saved["state"]))
    expected = saved["next_observations"]
    np.testing.assert_array_equal(_continued(env, saved["world"], saved["obs"], saved["info"], len(expected)),
                                  expected)  # fmt: skip
    again = pickle.loads(pickle.dumps(env))  # and it pickles in this version's layout
    assert "scene" in again.__getstate__() and again.reset(seed=3)[0].shape == env.reset(seed=3)[0].shape


def test_a_pickle_of_0_3_holding_its_model_and_data_continues_and_resets():
    """0.3 pickled the whole environment, model and data included, without what hands and the appearance
    families added (checked against a real 0.3 pickle: these eight attributes are all it lacks): here the 0.4
    pickle above, with the model and data it describes in place of MuJoCo's state."""
    from prosthetic_grasp.env.scene import PHYSICS_STATE, build_scene_model

    saved = pickle.loads(gzip.decompress(PICKLES_0_4.read_bytes()))["paper"]
    state = pickle.loads(saved["state"])
    state["model"] = model = build_scene_model(state["options"], load_hand("ours"), mug=False)
    state["data"] = data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state.pop("_physics"), PHYSICS_STATE)
    mujoco.mj_forward(model, data)
    for name in ("_appearance", "_appearance_changed", "_couplings", "_held", "_materials", "_palm_camera_id",
                 "_sizes", "hand"):  # fmt: skip
        del state[name]
    old = ProstheticGraspEnv.__new__(ProstheticGraspEnv)
    old.__setstate__(state)
    expected = saved["next_observations"]
    np.testing.assert_array_equal(_continued(old, {}, saved["obs"], saved["info"], len(expected)), expected)
    (a, _), (b, _) = old.reset(seed=9), ProstheticGraspEnv().reset(seed=9)
    np.testing.assert_array_equal(a, b)
