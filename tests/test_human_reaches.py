"""Recorded human reaches: the loader's validation, the alignment, selection, seeding and the command line."""

import json
import math
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.env import scene_constants as sc
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.human_reaches import (
    PACKAGED_REACHES,
    ReachDataError,
    load_reaches,
    read_reach_directory,
    read_reaches_npz,
    save_reaches_npz,
    select_reaches,
)
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.env.reach_replay import HOLD_TIME, HumanReachTransport

ORIGINALS = Path(__file__).resolve().parent / "data" / "human_reaches"  # four originals, unchanged (README there)


def _write_recording(directory: Path, name: str, t, x, q, phases) -> Path:
    (directory / "meta").mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}.json"
    path.write_text("".join(json.dumps({"t": a, "x": list(b), "q": list(c)}) + "\n" for a, b, c in zip(t, x, q)))
    (directory / "meta" / f"{name}_meta.json").write_text(json.dumps([[k, v] for k, v in phases.items()]))
    return path


def _straight_reach(n=120):
    """A recording that moves 30 cm along +x in 1.2 s and then 20 cm up; identity orientation."""
    t = 10.0 + np.arange(n) * 0.01
    x = np.zeros((n, 3))
    x[:80, 0] = np.linspace(-0.3, 0.0, 80)
    x[80:, 2] = np.linspace(0.0, 0.2, n - 80)
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    phases = {"start": t[0], "reached": t[79], "top": t[-1], "retract": t[-1] + 1, "rest": t[-1] + 2}
    return t.tolist(), x.tolist(), q.tolist(), phases


@pytest.fixture
def lab_dir(tmp_path):
    d = tmp_path / "lab"
    for name in ("11_aa_01", "11_bb_01", "12_aa_01"):
        _write_recording(d, name, *_straight_reach())
    return d


def test_shipped_archive_has_every_recording_valid():
    reaches = load_reaches()
    assert len(reaches) == 512
    assert {r.subject for r in reaches} == {f"0{i}" for i in range(1, 9)}
    assert {r.start_style for r in reaches} == {"fl", "fr", "nl", "nr"}
    for r in reaches:
        assert (np.diff(r.t) > 0).all() and np.allclose(np.linalg.norm(r.q, axis=1), 1.0)
        assert r.t[0] < r.phases["reached"] < r.t[-1]
    assert (PACKAGED_REACHES.parent / "LICENSE").read_text().startswith("BSD 2-Clause")


def test_shipped_archive_equals_the_original_files():
    originals = read_reach_directory(ORIGINALS)
    assert [r.name for r in originals] == ["01_fl_01", "02_nr_03", "04_nr_16", "08_fr_07"]
    shipped = {r.name: r for r in load_reaches()}
    for r in originals:
        s = shipped[r.name]
        assert np.array_equal(r.t, s.t) and r.phases == s.phases
        assert np.abs(r.x - s.x).max() < 1e-6 and np.abs(r.q - s.q).max() < 1e-6


def test_directory_round_trips_through_the_archive(lab_dir, tmp_path):
    reaches = read_reach_directory(lab_dir)
    assert [r.name for r in reaches] == ["11_aa_01", "11_bb_01", "12_aa_01"]
    back = read_reaches_npz(save_reaches_npz(reaches, tmp_path / "r.npz"))
    assert [r.name for r in back] == [r.name for r in reaches]
    assert all(np.array_equal(a.t, b.t) and np.allclose(a.x, b.x, atol=1e-7) for a, b in zip(reaches, back))


@pytest.mark.parametrize(
    "damage,needle",
    [
        (lambda t, x, q, p: t.__setitem__(50, t[49] - 0.001), "time is not increasing at sample 50"),
        (lambda t, x, q, p: x.__setitem__(7, [0.0, float("nan"), 0.0]), "x is not finite at sample 7"),
        (lambda t, x, q, p: q.__setitem__(3, [0.9, 0.0, 0.0, 0.0]), "q is not a unit quaternion at sample 3"),
        (lambda t, x, q, p: p.update(reached=t[-1] + 0.01, top=t[-1] + 0.02), "lies outside the recording"),
        (lambda t, x, q, p: p.__setitem__("top", t[-1] + 0.5), "top="),
        (lambda t, x, q, p: p.pop("reached"), "phase times lack reached"),
    ],
)
def test_damaged_recording_names_the_file_and_the_fault(tmp_path, damage, needle):
    t, x, q, phases = _straight_reach()
    damage(t, x, q, phases)
    path = _write_recording(tmp_path, "01_fl_01", t, x, q, phases)
    with pytest.raises(ReachDataError) as err:
        read_reach_directory(tmp_path)
    assert str(path) in str(err.value) and needle in str(err.value)


def test_unreadable_line_and_missing_meta_are_named(tmp_path):
    path = _write_recording(tmp_path, "01_fl_01", *_straight_reach())
    path.write_text(path.read_text() + "{not json\n")
    with pytest.raises(ReachDataError, match=r"01_fl_01.json: line 121 is not a sample"):
        read_reach_directory(tmp_path)
    _write_recording(tmp_path, "01_fl_01", *_straight_reach())
    (tmp_path / "meta" / "01_fl_01_meta.json").unlink()
    with pytest.raises(ReachDataError, match="phase file .* is missing"):
        read_reach_directory(tmp_path)
    with pytest.raises(ReachDataError, match="holds no recording"):
        read_reach_directory(tmp_path / "meta")


def test_selection_by_subject_style_and_name(lab_dir):
    reaches = read_reach_directory(lab_dir)
    assert [r.name for r in select_reaches(reaches, subjects="11")] == ["11_aa_01", "11_bb_01"]
    assert [r.name for r in select_reaches(reaches, start_styles=["aa"])] == ["11_aa_01", "12_aa_01"]
    assert [r.name for r in select_reaches(reaches, names="12_aa_01,11_bb_01")] == ["11_bb_01", "12_aa_01"]
    with pytest.raises(ReachDataError, match="unknown subject 13"):
        select_reaches(reaches, subjects="13")
    with pytest.raises(ReachDataError, match="unknown start style cc"):
        select_reaches(reaches, start_styles="cc")
    with pytest.raises(ReachDataError, match="no recording matches"):
        select_reaches(reaches, subjects="12", start_styles="bb")


def test_alignment_puts_the_palm_on_its_grasp_point_at_reached():
    """In the simulation, not just in the planned path: the carried palm is within 1 cm at `reached`."""
    env = ProstheticGraspEnv(transport="human")
    for seed in range(8):
        env.reset(seed=seed)
        transport = env.transport
        reached_step = round(transport.reached_time / sc.CONTROL_TIMESTEP)
        for _ in range(reached_step):
            env.step(np.array([-1.0]))  # fingers open: contact cannot push the hand
        palm = env.data.site_xpos[env.scene.palm_site]
        assert np.linalg.norm(palm - transport.grasp_point) < 0.01, env.current_reach.name
    env.close()


def test_replay_stretches_time_and_follows_the_recording():
    reach = load_reaches()[0]
    slow = HumanReachTransport(reach, np.array([0.0, 0.0, 0.1]), 0.0, 0.02, time_stretch=3.0)
    fast = HumanReachTransport(reach, np.array([0.0, 0.0, 0.1]), 0.0, 0.02, time_stretch=1.5)
    hold = round(HOLD_TIME / 0.02)
    assert slow.n_steps - hold == pytest.approx(2 * (fast.n_steps - hold), abs=2)
    assert slow.reached_time == pytest.approx(2 * fast.reached_time)
    # Path length in the table plane is kept (a rigid turn and shift); heights are only raised.
    recorded = np.linalg.norm(np.diff(reach.x[:, :2], axis=0), axis=1).sum()
    replayed = np.linalg.norm(np.diff(slow.positions[:, :2], axis=0), axis=1).sum()
    assert replayed == pytest.approx(recorded, rel=0.05)
    assert np.allclose(np.linalg.norm(slow.quats, axis=1), 1.0)
    with pytest.raises(ValueError, match="time_stretch"):
        HumanReachTransport(reach, np.zeros(3), 0.0, 0.02, time_stretch=0.0)


def test_orientation_is_the_grasp_pose_at_reached_and_turns_with_the_recording():
    reach = load_reaches()[100]
    heading = 0.7
    tr = HumanReachTransport(reach, np.array([0.1, 0.0, 0.1]), heading, 0.02)
    k = round(tr.reached_time / 0.02)
    q_grasp = np.array([math.cos(heading / 2), 0, 0, math.sin(heading / 2)])
    assert abs(np.dot(tr.quats[k], q_grasp)) > 0.999  # within ~5 degrees at the nearest control step
    angle_recorded = 2 * math.acos(min(1.0, abs(np.dot(reach.q[0], reach.q[-1]))))
    angle_replayed = 2 * math.acos(min(1.0, abs(np.dot(tr.quats[0], tr.quats[-1]))))
    assert angle_replayed == pytest.approx(angle_recorded, abs=0.02)


def test_excluded_subjects_are_never_drawn_and_resets_are_seeded():
    env = ProstheticGraspEnv(transport="human", subjects=["03", "05"])
    drawn = []
    for seed in range(40):
        env.reset(seed=seed)
        drawn.append(env.current_reach.name)
    assert {n[:2] for n in drawn} == {"03", "05"}
    again = ProstheticGraspEnv(transport="human", subjects="03,05")
    obs_a, _ = env.reset(seed=7)
    obs_b, _ = again.reset(seed=7)
    assert env.current_reach.name == again.current_reach.name
    assert np.array_equal(obs_a, obs_b)
    for _ in range(30):
        a = env.step(np.array([0.3]))
        b = again.step(np.array([0.3]))
    assert np.array_equal(a[0], b[0])
    # A pickled environment (as in checkpoints) continues identically and keeps its selection.
    copy = pickle.loads(pickle.dumps(env))
    assert len(copy.reaches) == len(env.reaches) == 128
    assert np.array_equal(copy.step(np.array([0.1]))[0], env.step(np.array([0.1]))[0])


def test_episode_ends_with_the_recording_and_reward_keeps_its_meaning():
    env = ProstheticGraspEnv(transport="human", reach_ids="01_fl_01", plane_offset=0.0)
    obs, info = env.reset(seed=0)
    assert obs.shape == (52,) and env.max_episode_steps == env.episode_steps == env.transport.n_steps
    steps, rewards = 0, []
    while True:
        obs, reward, terminated, truncated, info = env.step(np.array([-1.0]))  # never closes: no lift
        steps += 1
        rewards.append(reward)
        if terminated or truncated:
            break
    assert sum(rewards) == 0 and not info["is_success"]
    assert truncated == (steps == env.episode_steps)


def test_human_options_are_refused_with_the_model_transport():
    with pytest.raises(ValueError, match="subjects needs transport='human'"):
        ProstheticGraspEnv(subjects="01")
    with pytest.raises(ValueError, match="unknown transport"):
        ProstheticGraspEnv(transport="robot")


def test_cli_rollout_on_human_reaches_and_a_lab_directory(capsys, lab_dir):
    assert main(["rollout", "--transport", "human", "--subjects", "02", "--episodes", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 2
    assert main(["rollout", "--transport", "human", "--reaches", str(lab_dir), "--episodes", "1", "--json"]) == 0


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--transport", "human", "--subjects", "09"], "unknown subject 09"),
        (["--transport", "human", "--start-styles", "up"], "unknown start style up"),
        (["--transport", "human", "--subjects", "01", "--reach-ids", "02_fl_01"], "no recording matches"),
        (["--transport", "human", "--time-stretch", "0"], "--time-stretch=0.0 must be a finite number > 0"),
        (["--transport", "human", "--reaches", "/nonexistent"], "does not exist"),
        (["--subjects", "01"], "--subjects needs --transport human"),
        (["--transport", "walk"], "unknown transport 'walk'"),
    ],
)
def test_cli_bad_reach_options_one_line_exit_2(capsys, args, needle):
    assert main(["rollout", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1


def test_train_refuses_an_empty_selection_before_any_work(capsys, tmp_path):
    assert main(["train", "--transport", "human", "--start-styles", "xx", "--out", str(tmp_path / "run")]) == 2
    assert "unknown start style xx" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_evaluate_per_subject_gives_each_subject_its_rate_and_interval(tmp_path):
    from conftest import random_residual_policy

    from prosthetic_grasp.experiments.studies.robustness import robustness_table, run_per_subject

    lab = tmp_path / "lab"
    shutil.copytree(ORIGINALS, lab)  # subjects 01, 02, 04 and 08 in the original format
    policy, config = random_residual_policy("O0", transport="human", reaches=str(lab), subjects="01,02")
    rows = run_per_subject(tmp_path, policy, config.env, episodes=2)
    assert [(r["label"], r["policy"]) for r in rows] == [(s, p) for s in ("01", "02")
                                                         for p in ("trained", "reach expert")]  # fmt: skip
    for r in rows:
        assert r["episodes"] == 2 and 0 <= r["ci95"][0] <= r["success_rate"] <= r["ci95"][1] <= 1
    assert json.loads((tmp_path / "subjects.json").read_text()) == rows
    assert len(list((tmp_path / "subject_cells").glob("*/subject-*.json"))) == 2  # kept: the study resumes
    assert "| subject | 01 |" in robustness_table(rows)
    with pytest.raises(ValueError, match="--per-subject needs recorded reaches"):
        run_per_subject(tmp_path, policy, EnvOptions(), episodes=1)


def test_the_episodes_grasp_point_offset_is_in_its_world():
    env = ProstheticGraspEnv(transport="human", reach_ids=["01_fl_02"])
    offsets = [env.reset(seed=s)[1]["world"]["grasp_point_offset"] for s in range(5)]
    bound = env.options.plane_offset
    assert all(len(o) == 2 and max(map(abs, o)) <= bound for o in offsets) and len({tuple(o) for o in offsets}) == 5
    assert env.reset(seed=3)[1]["world"]["grasp_point_offset"] == offsets[3]  # the draw follows the seed
    assert "grasp_point_offset" not in ProstheticGraspEnv().reset(seed=0)[1]["world"]  # the model has none
