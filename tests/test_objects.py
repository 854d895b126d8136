"""The catalogue of objects of daily life (env/objects.py) and its option `objects`."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.env.catalogue import CATALOGUE, SIZE_LIMITS, YCB_ITEMS, check_item
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.objects import object_draw, parse_objects
from prosthetic_grasp.env.options import EnvOptionError, EnvOptions
from prosthetic_grasp.experiments.rollout import run_episode
from prosthetic_grasp.expert import ScriptedExpert


def test_every_item_has_its_published_size_within_what_a_hand_can_lift():
    assert len(YCB_ITEMS) >= 15 and parse_objects("ycb") == YCB_ITEMS == tuple(n for n in CATALOGUE if n in YCB_ITEMS)
    assert set(CATALOGUE) - set(YCB_ITEMS) == {"paper_cylinder"}
    assert parse_objects("ycb,paper_cylinder") == (*YCB_ITEMS, "paper_cylinder")
    assert parse_objects("plum,ycb") == ("plum", *(n for n in YCB_ITEMS if n != "plum"))
    for item in CATALOGUE.values():
        check_item(item)
        assert SIZE_LIMITS["mass"][0] <= item.mass <= SIZE_LIMITS["mass"][1]
    soup = CATALOGUE["tomato_soup_can"]
    assert (soup.shape, soup.size, soup.mass) == ("cylinder", (0.066, 0.101), 0.349)


def test_each_reset_draws_an_item_that_rests_on_the_table_as_catalogued():
    env = ProstheticGraspEnv(objects="ycb")
    seen, turns = set(), set()
    for seed in range(40):
        _, info = env.reset(seed=seed)
        item = CATALOGUE[info["world"]["object"]]
        seen.add(item.name)
        turns.add(round(info["world"]["object_turn"], 3))
        assert env.model.body_mass[env.scene.object_body] == pytest.approx(item.mass)
        handle = env.scene.handle_geom
        assert handle >= 0 and bool(env.model.geom_contype[handle]) == (item.shape == "mug")
        if not item.turns:  # round about the vertical: resting unturned, as the paper's cylinder
            assert np.array_equal(env.data.qpos[env.scene.obj_qadr + 3 : env.scene.obj_qadr + 7], [1.0, 0.0, 0.0, 0.0])
        if seed < 12:  # it lies still where it was put: 0.3 s with the hand still far away
            start = env.data.qpos[env.scene.obj_qadr : env.scene.obj_qadr + 3].copy()
            for _ in range(15):
                env.step(np.array([-1.0]))
            assert np.linalg.norm(env.data.qpos[env.scene.obj_qadr : env.scene.obj_qadr + 3] - start) < 0.002, item.name
    assert len(seen) >= 12 and len(turns) > 10  # many items, boxes and mugs at many yaws
    again = ProstheticGraspEnv(objects="ycb")
    assert again.reset(seed=7)[1]["world"] == env.reset(seed=7)[1]["world"]  # the draw follows the seed


def test_a_weight_draws_an_item_more_often_and_weight_one_changes_nothing():
    assert object_draw("plum:3,ycb,plum") == (("plum", 3), *((n, 1) for n in YCB_ITEMS if n != "plum"))
    assert parse_objects("ycb,paper_cylinder:5") == parse_objects("ycb,paper_cylinder")  # each item once
    plain, ones = ProstheticGraspEnv(objects="ycb,paper_cylinder"), ProstheticGraspEnv(objects="ycb:1,paper_cylinder:1")
    assert [plain.reset(seed=s)[1]["world"] for s in range(10)] == [ones.reset(seed=s)[1]["world"] for s in range(10)]
    weighted = ProstheticGraspEnv(objects="ycb,paper_cylinder:5")  # 5 of 25: a fifth of the resets
    cylinders = sum(weighted.reset(seed=s)[1]["world"]["object"] == "paper_cylinder" for s in range(300))
    assert 40 <= cylinders <= 80  # binomial(300, 0.2): mean 60, sd 7


def test_the_expert_grasps_a_soup_can_and_a_tennis_ball():
    for name in ("tomato_soup_can", "tennis_ball"):
        env = ProstheticGraspEnv(objects=name)
        assert sum(run_episode(env, ScriptedExpert(), seed).success for seed in range(3)) >= 2, name


def test_the_paper_cylinder_as_an_item_replays_the_paper_world():
    paper, item = ProstheticGraspEnv(), ProstheticGraspEnv(objects="paper_cylinder")
    for seed in (0, 1):
        a = run_episode(paper, ScriptedExpert.preset("reach"), seed, record=True)
        b = run_episode(item, ScriptedExpert.preset("reach"), seed, record=True)
        assert a.success and b.success and a.length == b.length
        assert np.abs(np.array(a.observations) - np.array(b.observations)).max() < 1e-4


def test_the_paper_world_has_no_catalogue_and_no_handle():
    env = ProstheticGraspEnv()
    names = [env.model.geom(i).name for i in range(env.model.ngeom)]
    assert env._catalogue == () and "object_handle" not in names
    _, info = env.reset(seed=0)
    assert "object" not in info["world"] and env.model.geom_priority[env.scene.object_geom] == 0


def test_a_randomized_friction_now_governs_the_objects_contacts():
    """MuJoCo takes the larger of two geoms' friction, and the hand's and table's are 1: without priority, an
    object friction below 1 changed nothing (the robustness grid's friction cells measured the paper's world)."""
    env = ProstheticGraspEnv(randomization={"object_friction": (0.2, 0.2)})
    env.reset(seed=0)
    mujoco.mj_forward(env.model, env.data)
    d = env.data
    frictions = [d.contact[i].friction[0] for i in range(d.ncon) if env.scene.object_geom in (d.contact[i].geom1,
                                                                                         d.contact[i].geom2)]
    assert frictions and all(f == pytest.approx(0.2) for f in frictions)


@pytest.mark.parametrize(
    "settings,needle",
    [
        ({"objects": "teapot"}, "unknown object 'teapot'; choose ycb, a catalogue file"),
        ({"objects": ","}, "names no object"),
        ({"objects": "ycb,paper_cylinder:0"}, "the weight after ':' must be an integer from 1 to 100"),
        ({"objects": "plum:two"}, "the weight after ':' must be an integer from 1 to 100"),
        ({"objects": "mug", "randomization": {"object_radius": (0.02, 0.03)}}, "cannot be combined"),
    ],
)
def test_bad_objects_are_refused_in_one_line(settings, needle):
    with pytest.raises(EnvOptionError, match=needle):
        EnvOptions(**settings)


def test_the_objects_command_lists_the_catalogue(capsys):
    assert main(["objects", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert set(listed) == set(CATALOGUE) and listed["mug"]["mass"] == CATALOGUE["mug"].mass
    assert main(["rollout", "--episodes", "1", "--objects", "teapot"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "unknown object 'teapot'" in err and "tomato_soup_can" in err


def test_solvable_objects_tries_every_family_member_on_each_item(tmp_path, capsys):
    out = tmp_path / "objects.csv"
    assert main(["solvable", "--objects", "tennis_ball", "--episodes", "1", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["tennis_ball"]
    rows = out.read_text().splitlines()
    assert rows[0].startswith("object,seed,solvable") and len(rows) == 2 and len(rows[1].split(",")[-1]) == 48
    assert summary["episodes"] == 1 and summary["oracle"]["rate"] >= summary["expert"]["rate"]


def test_the_robustness_grid_has_the_catalogue_as_a_family():
    from prosthetic_grasp.experiments.studies.robustness import GRID, measure_cell

    assert [kwargs["objects"] for _, kwargs in GRID["objects"]][-1] == "ycb"
    expert = {"expert": lambda n: ScriptedExpert(n_actions=n)}
    (row,) = measure_cell(EnvOptions(), ("objects", 3, "all of YCB", {"objects": "ycb"}), expert, 2, 0)
    assert row["episodes"] == 2 and row["family"] == "objects"
    # A run trained on the catalogue meets the varied cylinder in the object families (not a refused combination).
    (row,) = measure_cell(EnvOptions(objects="ycb"), ("object_radius", 1, "2-3 cm", GRID["object_radius"][0][1]),
                          expert, 1, 0)  # fmt: skip
    assert row["episodes"] == 1


def test_the_object_expert_acts_as_the_member_chosen_for_the_item_it_holds():
    from prosthetic_grasp.expert.scripted_expert import FAMILY, OBJECT_MEMBERS, ObjectExpert, member_index

    assert set(OBJECT_MEMBERS) == set(YCB_ITEMS)
    assert all(FAMILY[member_index(v)] == {**FAMILY[0], **v} for v in OBJECT_MEMBERS.values())
    demonstrator = ObjectExpert()
    for options, member in ((EnvOptions(objects="plum"), ScriptedExpert(**OBJECT_MEMBERS["plum"])),
                            (EnvOptions(), ScriptedExpert())):  # fmt: skip
        env = ProstheticGraspEnv(options)
        obs, info = env.reset(seed=3)
        for _ in range(200):
            assert info.get("object") == (options.objects or None)  # every step names the item carried
            action = demonstrator(obs, info)
            assert np.array_equal(action, member.act(info))
            obs, _, _, _, info = env.step(action)
    assert demonstrator.critical_distance == max(v.get("critical_distance", 0.15) for v in OBJECT_MEMBERS.values())


def test_the_daily_preset_trains_across_the_catalogue_and_evaluates_per_object(tmp_path, capsys):
    from prosthetic_grasp.experiments.training.config import make_config

    config = make_config("daily")
    assert (config.env.objects, config.expert, config.residual, config.twin_q) == ("ycb,paper_cylinder", "reach",
                                                                                   True, True)  # fmt: skip
    assert (config.test_episodes, config.test_same_episodes) == (40, True)
    run = tmp_path / "daily"
    assert main(["train", "--preset", "daily", "--no-progress", "--out", str(run), "--frames", "300",
                 "--learning-starts", "100", "--epoch-frames", "150", "--test-episodes", "1"]) == 0  # fmt: skip
    capsys.readouterr()
    argv = ["evaluate", str(run), "--per-object", "--objects", "peach,mug", "--episodes", "2", "--json"]
    assert main(argv) == 0
    rows = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert [(r["label"], r["policy"]) for r in rows] == [
        (item, policy) for item in ("peach", "mug")
        for policy in ("trained", "expert", "object expert", "reach expert")]  # the last: the expert it corrects
    assert all(r["episodes"] == 2 for r in rows) and json.loads((run / "objects.json").read_text()) == rows
    assert len(list((run / "object_cells").glob("*/object-*.json"))) == 2  # kept, so the study resumes
    refused = ((["--objects", ""], "--per-object needs objects"), (["--robustness"], "two studies"),
               (["--families", "tremor"], "--families needs"))  # fmt: skip
    for extra, needle in refused:
        assert main(["evaluate", str(run), "--per-object", *extra]) == 2
        assert needle in capsys.readouterr().err
    assert main(["evaluate", str(run), "--per-subject"]) == 2  # a run on the minimum-jerk model has no subjects
    assert "--per-subject needs recorded reaches" in capsys.readouterr().err
    assert main(["evaluate", str(run), "--per-subject", "--per-object"]) == 2
    assert "--per-object and --per-subject are two studies" in capsys.readouterr().err


def test_figure_frames_shows_each_item_lifted(tmp_path):
    from PIL import Image

    from prosthetic_grasp.experiments.figures import object_frames_figure
    from prosthetic_grasp.expert.scripted_expert import ObjectExpert

    out = object_frames_figure(ObjectExpert(), EnvOptions(objects="tennis_ball,tuna_fish_can"), 0, tmp_path / "f.png")
    picture = np.asarray(Image.open(out).convert("L"), dtype=float)
    left, right = picture[:, : picture.shape[1] // 5], picture[:, picture.shape[1] // 5 : 2 * picture.shape[1] // 5]
    assert left.std() > 20 and right.std() < left.std() / 2  # the ball lifted; the tuna can (out of reach) blank
