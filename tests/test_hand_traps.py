"""What a lab's own hand file gets wrong without MuJoCo saying so: each trap refused in one line, warned about by
`hand check`, or handled (actuators in any order, relative includes, chained couplings, the palm camera's name)."""

import json
from pathlib import Path

import numpy as np
import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.hand_check import hand_report
from prosthetic_grasp.env.hands import HandError, compose_scene, load_hand
from prosthetic_grasp.experiments.rollout import run_episode
from prosthetic_grasp.expert import ScriptedExpert

THREE = Path(__file__).resolve().parent / "data" / "three_finger"
XML = (THREE / "hand.xml").read_text()
TOML = (THREE / "hand.toml").read_text()
TIP = """<body name="f1_distal" pos="0 -0.035 0">
          <joint name="f1_distal" range="0 1.57"/>
          <geom type="capsule" fromto="0 0 0 0 -0.035 0" size="0.008"/>
          <body name="f1_tip" pos="0 -0.035 0">
            <joint name="f1_tip" range="0 1.57"/>
            <geom type="capsule" fromto="0 0 0 0 -0.01 0" size="0.007"/>
          </body>
        </body>"""
DISTAL = """<body name="f1_distal" pos="0 -0.035 0">
          <joint name="f1_distal" range="0 1.57"/>
          <geom type="capsule" fromto="0 0 0 0 -0.035 0" size="0.008"/>
        </body>"""


def hand(tmp_path: Path, xml: str = XML, toml: str = TOML, **files: str) -> str:
    """A copy of the three-finger test hand with its files changed; returns its declaration's path."""
    (tmp_path / "hand.xml").write_text(xml)
    (tmp_path / "hand.toml").write_text(toml)
    for name, text in files.items():
        (tmp_path / name.replace("_", ".")).write_text(text)
    return str(tmp_path / "hand.toml")


def refused(path: str, capsys) -> str:
    """`hand check` of a hand it refuses: exit 2 and the one line it says."""
    assert main(["hand", "check", path]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_a_finger_actuator_that_is_not_a_velocity_servo_is_refused(tmp_path, capsys):
    xml = XML.replace('<velocity name="f2_servo" joint="f2_proximal" kv="5"',
                      '<motor name="f2_servo" joint="f2_proximal"')  # fmt: skip
    message = refused(hand(tmp_path, xml), capsys)
    assert "finger actuator 'f2_servo' is not a velocity servo" in message


def test_top_level_defaults_that_the_table_and_object_would_take_are_refused(tmp_path, capsys):
    xml = XML.replace("  <default>\n", '  <default>\n    <geom friction="2 0.01 0.001" solref="0.01 1"/>\n', 1)
    message = refused(hand(tmp_path, xml), capsys)
    assert "top-level <default> sets geom friction, solref" in message and "childclass" in message


def test_an_option_the_scene_drops_is_named_in_a_warning(tmp_path, capsys):
    option = '  <option timestep="0.001" gravity="0 0 -1"/>\n'
    path = hand(tmp_path, XML.replace("  <default>\n", option + "  <default>\n", 1))
    assert main(["hand", "check", path]) == 0
    out = capsys.readouterr().out
    assert "warning: the scene drops the hand file's <option> (gravity=0 0 -1, timestep=0.001)" in out
    assert ProstheticGraspEnv(hand=path).model.opt.timestep == 0.002  # the scene's


def test_a_second_actuator_default_in_one_class_is_warned_and_each_held_servo_shows_its_gains():
    report = hand_report("authors", resets=1)  # the authors' file: position and velocity defaults in one class
    assert any("default class 'authors' sets 2 actuator defaults (position, velocity)" in w for w in report["warnings"])
    held = report["held"][0]
    assert held["actuator"] == "A_thumb_C" and held["kp"] == 1.0  # its class's kp 10 lost, as MuJoCo compiled it
    assert hand_report("ours", resets=1)["held"][0]["kp"] == 5.0 and not hand_report("ours", resets=1)["warnings"]


def test_actuators_without_the_class_of_their_defaults_are_warned_and_unlimited_force_is_said(tmp_path, capsys):
    xml = XML.replace('<joint type="hinge" axis="0 0 1" damping="0.2" armature="0.01" limited="true"/>',
                      '<joint type="hinge" axis="0 0 1" damping="0.2" armature="0.01" limited="true"/>\n'
                      '      <velocity kv="5" ctrlrange="-1 1" forcerange="-0.6 0.6"/>')  # fmt: skip
    xml = xml.replace('<velocity name="t_servo" joint="t_proximal" kv="5" ctrlrange="-1 1" forcerange="-0.6 0.6"/>',
                      '<velocity name="t_servo" joint="t_proximal" kv="5" ctrlrange="-1 1"/>')  # fmt: skip
    assert main(["hand", "check", hand(tmp_path, xml), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert any("actuator 'f1_servo' names no class" in w and "tri" in w for w in report["warnings"])
    assert [f["force_range"] for f in report["fingers"]] == [[-0.6, 0.6], [-0.6, 0.6], "unlimited"]


def test_finger_actuators_in_another_order_are_mapped_by_name(tmp_path):
    lines = XML.splitlines(keepends=True)
    servos = [i for i, line in enumerate(lines) if "<velocity name=" in line]
    order = [servos[2], servos[0], servos[1]]  # thumb's servo first in the model
    reordered = "".join(lines[order[servos.index(i)]] if i in servos else line for i, line in enumerate(lines))
    path = hand(tmp_path, reordered)
    env = ProstheticGraspEnv(hand=path, action_mode="fingers")
    env.reset(seed=3)
    for _ in range(5):
        env.step(np.array([-1.0, -1.0, 1.0]))  # open the fingers, close the thumb
    thumb = env.data.qpos[env.model.jnt_qposadr[env.model.joint("t_proximal").id]]
    first = env.data.qpos[env.model.jnt_qposadr[env.model.joint("f1_proximal").id]]
    assert thumb > 0.8 and first < 0.77  # from 0.785 (half closed): each servo drives its own finger
    ours = run_episode(ProstheticGraspEnv(hand=str(THREE / "hand.toml")), ScriptedExpert(), 11)
    theirs = run_episode(ProstheticGraspEnv(hand=path), ScriptedExpert(), 11)
    assert theirs.episode_return == ours.episode_return and theirs.success == ours.success


def test_a_relative_include_is_read_from_the_hand_files_folder(tmp_path):
    start, end = XML.index("  <actuator>"), XML.index("</actuator>") + len("</actuator>\n")
    xml = XML[:start] + '  <include file="parts/actuators.xml"/>\n' + XML[end:]
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "actuators.xml").write_text(f"<mujoco>\n{XML[start:end]}</mujoco>\n")
    env = ProstheticGraspEnv(hand=hand(tmp_path, xml))
    assert [env.model.actuator(i).name for i in range(env.model.nu)][-3:] == ["f1_servo", "f2_servo", "t_servo"]
    (tmp_path / "parts" / "actuators.xml").unlink()
    load_hand.cache_clear()  # (the declaration and its scene are read once a process)
    compose_scene.cache_clear()
    with pytest.raises(HandError, match="<include file='parts/actuators.xml'> does not exist"):
        load_hand(str(tmp_path / "hand.toml"))


def test_a_joint_the_declaration_leaves_out_is_warned_and_chained_couplings_follow_at_reset(tmp_path, capsys):
    chained = XML.replace(DISTAL, TIP).replace(
        '<joint joint1="f1_distal" joint2="f1_proximal" polycoef="0 1 0 0 0"/>',
        '<joint joint1="f1_distal" joint2="f1_proximal" polycoef="0 1 0 0 0"/>\n'
        '    <joint joint1="f1_tip" joint2="f1_distal" polycoef="0 0.5 0 0 0"/>')  # fmt: skip
    left_out = hand(tmp_path, chained)
    assert main(["hand", "check", left_out]) == 0
    assert "the hand's joint(s) f1_tip are in the model but not in the declaration's joints" in capsys.readouterr().out
    listed = tmp_path / "listed"
    listed.mkdir()
    path = hand(listed, chained, TOML.replace('"f1_distal",', '"f1_distal", "f1_tip",'))
    report = hand_report(path, resets=1)
    assert report["couplings"] == 4 and not report["warnings"]
    env = ProstheticGraspEnv(hand=path)
    env.reset(seed=0)
    q = {j: env.data.qpos[env.model.jnt_qposadr[env.model.joint(j).id]] for j in ("f1_proximal", "f1_distal", "f1_tip")}
    assert q["f1_proximal"] == pytest.approx(0.785) and q["f1_distal"] == pytest.approx(q["f1_proximal"])
    assert q["f1_tip"] == pytest.approx(0.5 * q["f1_distal"])  # set from the distal joint, itself set first


def test_the_palm_camera_is_found_under_the_name_the_hand_declares(tmp_path):
    xml = XML.replace('<site name="tri_palm_centre" pos="0 0 0" size="0.004"/>',
                      '<site name="tri_palm_centre" pos="0 0 0" size="0.004"/>\n'
                      '      <camera name="tri_cam" pos="0.011 0 0" xyaxes="0 -1 0 0 0 1" fovy="75"/>')  # fmt: skip
    toml = TOML.replace('palm_site = "tri_palm_centre"', 'palm_site = "tri_palm_centre"\ncamera = "tri_cam"')
    path = hand(tmp_path, xml, toml)
    assert ProstheticGraspEnv(hand=path, camera="palm").camera == "tri_cam"
    with pytest.raises(ValueError, match="unknown camera 'nope'"):
        ProstheticGraspEnv(hand=path, camera="nope")
