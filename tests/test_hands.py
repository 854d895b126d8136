"""The hand interface: hands declared once (env/hands.py), the authors' hand, a third hand, and bad hands."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.hands import HANDS_DIR, HandError, build_model, compose_scene, load_hand
from prosthetic_grasp.env.options import EnvOptionError, EnvOptions
from prosthetic_grasp.expert.scripted_expert import ScriptedExpert, make_expert
from tests.test_training import TINY_FLAGS

THREE = str(Path(__file__).parent / "data" / "three_finger" / "hand.toml")


def _episode(env: ProstheticGraspEnv, seed: int, expert: ScriptedExpert) -> dict:
    obs, info = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(expert.act(info))
        if terminated or truncated:
            return info


def test_the_default_hand_is_ours_and_its_declaration_matches_its_model():
    assert EnvOptions().hand == "ours"
    hand = load_hand("ours")
    m = ProstheticGraspEnv().model
    hinges = [m.joint(i).name for i in range(m.njnt) if m.jnt_type[i] == 3]
    assert tuple(hinges) == hand.joints and len(hand.fingers) == 5
    np.testing.assert_allclose(hand.closing_ctrl(m), [1, 1, 1, 1, -0.57 / 1.57])
    assert compose_scene(hand) == compose_scene(load_hand("ours"))  # composed once, the same every time


def test_authors_hand_has_the_papers_sizes_and_its_own_servos():
    env = ProstheticGraspEnv(hand="authors")
    hand, m = env.hand, env.model
    assert hand.joints[:2] == ("PPJ", "PDJ") and env.observation_space.shape == (52,)
    assert ProstheticGraspEnv(hand="authors", action_mode="fingers").action_space.shape == (5,)
    # kv 50, force +-1 on the fingers; the thumb proximal geared -1 with force +-2: it closes on a positive control
    np.testing.assert_allclose(m.actuator("A_index_proximal").gainprm[0], 50)
    np.testing.assert_allclose(m.actuator("A_thumb_proximal").forcerange, [-2, 2])
    np.testing.assert_allclose(hand.closing_ctrl(m)[-1], 0.57 / 1.57)
    obs, info = env.reset(seed=0)
    assert info["closure"] == pytest.approx(0.5)
    d = env.data
    # the thumb's distal joint follows the authors' coupling TPJ = 0.9 TDJ
    assert d.qpos[m.joint("TDJ").qposadr[0]] == pytest.approx(d.qpos[m.joint("TPJ").qposadr[0]] / 0.9)
    assert d.qpos[m.joint("TCJ").qposadr[0]] == pytest.approx(1.05)


def test_the_fully_open_expert_grasps_with_the_authors_hand():
    env = ProstheticGraspEnv(hand="authors")
    wins = [_episode(env, 3_000 + s, ScriptedExpert.preset("open"))["is_success"] for s in range(4)]
    assert sum(wins) >= 3, wins


def test_a_third_hand_is_two_files_and_trains_through_the_same_commands(tmp_path):
    env = ProstheticGraspEnv(hand=THREE)
    assert env.observation_space.shape == (6 + 14 + 6 + 12 + 4,)  # O0 of a 6-joint hand
    assert ProstheticGraspEnv(hand=THREE, action_mode="fingers").action_space.shape == (3,)
    wins = [_episode(env, 5_000 + s, ScriptedExpert())["is_success"] for s in range(3)]
    assert sum(wins) >= 2, wins  # the paper's expert grasps with it (50 of 50 measured)
    run = tmp_path / "tri"
    assert main(["train", "--no-progress", "--seed", "0", *TINY_FLAGS, "--frames", "2000", "--hand", THREE,
                 "--out", str(run)]) == 0  # fmt: skip
    config = json.loads((run / "config.json").read_text())
    assert config["env"]["hand"] == THREE and config["frames"] == 2000
    assert main(["evaluate", str(run), "--episodes", "2", "--json"]) == 0
    assert main(["evaluate", str(run), "--episodes", "2", "--hand", "ours"]) == 2  # another hand: refused
    assert main(["hand", "check", THREE]) == 0


def test_unknown_hands_and_broken_declarations_fail_in_one_line(tmp_path, capsys):
    with pytest.raises(EnvOptionError, match="unknown hand 'nope'; choose ours, authors") as err:
        EnvOptions(hand="nope")
    assert err.value.option == "hand"
    broken = tmp_path / "hand.toml"
    ours = HANDS_DIR / "ours"
    text = (ours / "hand.toml").read_text().replace('model = "hand.xml"', f'model = "{ours}/hand.xml"')
    broken.write_text(text.replace('"index_act"', '"index_servo"'))
    with pytest.raises(HandError, match="no actuator named 'index_servo'"):
        load_hand(str(broken))
    broken.write_text(text.replace('palm_site = "palm_centre"\n', ""))
    with pytest.raises(HandError, match="lacks palm_site"):
        load_hand(str(broken))
    (tmp_path / "notxml.xml").write_text("this is not a model")
    broken.write_text(text.replace(f'model = "{ours}/hand.xml"', 'model = "notxml.xml"'))
    with pytest.raises(HandError, match="is not XML"):
        load_hand(str(broken))
    assert main(["hand", "check", str(tmp_path / "missing.toml")]) == 2
    assert "unknown hand" in capsys.readouterr().err
    assert main(["rollout", "--hand", "nope", "--episodes", "1"]) == 2
    assert main(["experiment", "fig4a", "--hand", "nope", "--seeds", "1", "--out", str(tmp_path / "x")]) == 2
    assert "unknown hand 'nope'" in capsys.readouterr().err


def test_build_model_names_what_mujoco_refused(tmp_path):
    bad = '<mujoco><worldbody><body name="hand"><geom type="nosuch"/></body></worldbody></mujoco>'
    (tmp_path / "bad.xml").write_text(bad)
    text = (HANDS_DIR / "ours" / "hand.toml").read_text().replace('model = "hand.xml"', 'model = "bad.xml"')
    (tmp_path / "hand.toml").write_text(text)
    with pytest.raises(HandError, match="does not compile in the scene"):
        load_hand(str(tmp_path / "hand.toml"))
    assert build_model(load_hand("ours")).njnt == 13


def test_the_palm_site_must_be_at_the_root_bodys_origin(tmp_path):
    ours = HANDS_DIR / "ours"
    (tmp_path / "hand.xml").write_text((ours / "hand.xml").read_text().replace(
        '<site name="palm_centre" pos="0 0 0"/>', '<site name="palm_centre" pos="0.01 0 0"/>'))
    (tmp_path / "hand.toml").write_text((ours / "hand.toml").read_text())
    with pytest.raises(HandError, match="is 10.0 mm from the root body's origin"):
        load_hand(str(tmp_path / "hand.toml"))


def test_camera_randomization_leaves_the_scene_cameras_of_a_hand_without_a_palm_camera():
    env = ProstheticGraspEnv(hand=THREE, randomization={"camera_shift": [0.005, 0.01], "camera_tilt": [0.1, 0.2]})
    before = env.model.cam_pos.copy(), env.model.cam_quat.copy()
    env.reset(seed=0)
    np.testing.assert_array_equal(env.model.cam_pos, before[0])
    np.testing.assert_array_equal(env.model.cam_quat, before[1])


def test_a_hand_declares_its_expert_and_every_command_uses_it_without_a_flag(capsys):
    from conftest import run_cli

    from prosthetic_grasp.expert.scripted_expert import EXPERT_PRESETS, make_expert

    authors, ours = load_hand("authors"), load_hand("ours")
    assert authors.expert_parameters == {"h_open": 0.0} and ours.expert == ()
    assert make_expert("paper", 1, authors) == ScriptedExpert(h_open=0.0)
    assert make_expert("paper", 1, ours) == ScriptedExpert()  # the paper's world is untouched
    assert make_expert("reach", 1, authors) == ScriptedExpert(**EXPERT_PRESETS["reach"])  # a preset overrides it
    done = run_cli("rollout", "--hand", "authors", "--episodes", "4", "--seed", "3000", "--json")
    assert done.returncode == 0 and json.loads(done.stdout)["success_rate"] >= 0.75  # 0 % with h_open 0.2
    checked = run_cli("hand", "check", "authors")
    assert "expert: h_open 0 (on top of eq. 5)" in checked.stdout


@pytest.mark.parametrize("table,message", [
    ("[expert]\nh_opn = 0.0\n", "unknown key 'h_opn'; it may set gain, h_open"),
    ("[expert]\nh_open = 1.5\n", r"h_open = 1.5 is outside \[0, 1\]"),
    ("[expert]\nclose_distance = -0.1\n", r"close_distance = -0.1 is outside \[0, 0.5\]"),
    ('expert = "open"\n', "must be a table of gain"),
])  # fmt: skip
def test_an_expert_declaration_outside_what_the_expert_takes_is_one_line(tmp_path, table, message):
    ours = HANDS_DIR / "ours"
    text = (ours / "hand.toml").read_text().replace('model = "hand.xml"', f'model = "{ours}/hand.xml"')
    first_table = text.index("\n[")  # the [expert] table (or key) goes before ours' first table
    path = tmp_path / f"hand_{abs(hash(table))}.toml"
    path.write_text(text[:first_table] + "\n" + table + text[first_table:] if table.startswith("expert =")
                    else text + "\n" + table)  # fmt: skip
    with pytest.raises(HandError, match=message):
        load_hand(str(path))
    assert main(["hand", "check", str(path)]) == 2


def test_a_hand_slower_than_the_papers_gets_eq5_retimed_and_its_expert_grasps(tmp_path):
    ours = HANDS_DIR / "ours"
    text = (ours / "hand.toml").read_text().replace('model = "hand.xml"', f'model = "{ours}/hand.xml"')
    (tmp_path / "hand.toml").write_text(text.replace("full_stroke_time = 1.57", "full_stroke_time = 3.14"))
    slow = load_hand(str(tmp_path / "hand.toml"))
    assert slow.slowdown == 2.0 and load_hand("ours").slowdown == 1.0 and load_hand("authors").slowdown == 1.0
    expert = make_expert("paper", hand=slow)
    assert (expert.critical_distance, expert.gain) == (0.3, 4.0)  # twice as far out, twice the gain
    assert make_expert("paper", hand=load_hand("ours")) == ScriptedExpert()  # the paper's hand: unchanged
    env = ProstheticGraspEnv(hand=str(tmp_path / "hand.toml"))
    wins = [_episode(env, 9_000 + s, expert)["is_success"] for s in range(4)]
    assert all(wins), wins  # (the paper's values: 0 of 20)
