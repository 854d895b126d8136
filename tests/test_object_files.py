"""A lab's own objects: a TOML catalogue file named in `objects` (env/object_files.py), and `objects --check`."""

from __future__ import annotations

import pickle

import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.env import objects
from prosthetic_grasp.env.catalogue import CATALOGUE
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.objects import object_draw
from prosthetic_grasp.env.options import EnvOptionError, EnvOptions
from prosthetic_grasp.experiments.rollout import run_episode
from prosthetic_grasp.expert import ScriptedExpert

TWIN = """
[items.soup_twin]   # the built-in tomato soup can, declared by a lab
shape = "cylinder"
size = [0.066, 0.101]
mass = 0.349
material = "metal"

[items.soap_bar]
shape = "box"
size = [0.09, 0.06, 0.035]
mass = 0.12
friction = 0.4
front = false
source = "weighed and measured, 2026-12"
"""


@pytest.fixture(autouse=True)
def _no_items_read_before():
    objects._LAB_ITEMS.clear()
    yield
    objects._LAB_ITEMS.clear()


@pytest.fixture
def lab_file(tmp_path):
    path = tmp_path / "lab_items.toml"
    path.write_text(TWIN)
    return path


def test_a_lab_item_like_a_built_in_one_gives_the_same_episodes(lab_file):
    # one item of a file and the built-in item it copies: the same draws, physics and outcome, seed for seed
    twin = lab_file.parent / "twin.toml"
    twin.write_text(TWIN.split("[items.soap_bar]")[0])
    lab, built_in = ProstheticGraspEnv(objects=str(twin)), ProstheticGraspEnv(objects="tomato_soup_can")
    expert = ScriptedExpert.preset("reach")
    for seed in (0, 1, 2):
        a, b = run_episode(lab, expert, seed), run_episode(built_in, expert, seed)
        assert (a.success, a.episode_return) == (b.success, b.episode_return)
    assert lab.world["object"] == "soup_twin"


def test_a_file_mixes_with_built_in_names_and_its_items_take_weights(lab_file):
    draw = dict(object_draw(f"plum,{lab_file},soap_bar:4"))
    assert draw == {"plum": 1, "soup_twin": 1, "soap_bar": 4}
    soap = objects.item_named("soap_bar")
    assert (soap.friction, soap.turns, soap.ycb) == (0.4, False, "weighed and measured, 2026-12")
    env = ProstheticGraspEnv(objects=f"{lab_file},plum")
    seen = {env.reset(seed=s)[1]["world"]["object"] for s in range(30)}
    assert seen == {"soup_twin", "soap_bar", "plum"}
    assert env.model.geom_friction[env.scene.object_geom][0] in (0.4, CATALOGUE["plum"].friction, 0.5)


def test_an_environment_with_lab_items_unpickles_in_a_process_that_never_read_the_file(lab_file):
    env = ProstheticGraspEnv(objects=str(lab_file))
    env.reset(seed=3)
    blob = pickle.dumps(env)
    objects._LAB_ITEMS.clear()  # a worker process: nothing read yet
    again = pickle.loads(blob)
    assert again.world == env.world and again.scene.model.body_mass[again.scene.object_body] == pytest.approx(
        env.scene.model.body_mass[env.scene.object_body])


def test_objects_check_prints_the_items_of_a_valid_file(lab_file, capsys):
    assert main(["objects", "--check", str(lab_file)]) == 0
    out = capsys.readouterr().out
    assert "| soup_twin |" in out and "| soap_bar |" in out and "2 item(s)" in out


@pytest.mark.parametrize("change, item, field", [
    (('shape = "cylinder"', 'shape = "cone"'), "soup_twin", "shape"),
    (("mass = 0.349", "mass = 4.5"), "soup_twin", "mass"),
    (("size = [0.066, 0.101]", "size = [0.30, 0.101]"), "soup_twin", "size"),
    (("size = [0.066, 0.101]", "size = [0.066]"), "soup_twin", "size"),
    (("mass = 0.349\n", ""), "soup_twin", "mass"),
    (("[items.soup_twin]", "[items.apple]"), "apple", "name"),
    (('material = "metal"', 'material = "rubber"'), "soup_twin", "material"),
    (("friction = 0.4", "friction = 7"), "soap_bar", "friction"),
    (("front = false", "front = 1"), "soap_bar", "front"),
    (("front = false", "colour = 'red'"), "soap_bar", "colour"),
])  # fmt: skip
def test_a_bad_catalogue_file_is_refused_in_one_line_naming_the_item_and_field(tmp_path, capsys, change, item, field):
    path = tmp_path / "bad.toml"
    path.write_text(TWIN.replace(*change))
    assert main(["objects", "--check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"item {item!r}" in err and f"field {field!r}" in err, err
    with pytest.raises(EnvOptionError, match=f"field {field!r}"):  # and before any episode, wherever it is named
        EnvOptions(objects=f"ycb,{path}")


def test_a_missing_or_broken_file_is_refused_with_its_name(tmp_path, capsys):
    assert main(["objects", "--check", str(tmp_path / "none.toml")]) == 2
    err = capsys.readouterr().err
    assert "none.toml" in err and "not found" in err
    broken = tmp_path / "broken.toml"
    broken.write_text("[items.x\nshape = ")
    assert main(["objects", "--check", str(broken)]) == 2
    assert "not valid TOML" in capsys.readouterr().err


def test_every_command_refuses_a_bad_file_before_any_episode(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(TWIN.replace('shape = "box"', 'shape = "torus"'))
    assert main(["rollout", "--objects", f"ycb,{path}", "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "item 'soap_bar', field 'shape'" in err


def test_two_files_that_give_one_name_two_items_are_refused(lab_file, tmp_path):
    other = tmp_path / "other.toml"
    other.write_text(TWIN.replace("mass = 0.349", "mass = 0.5"))
    with pytest.raises(EnvOptionError, match="'soup_twin' .* differs"):
        EnvOptions(objects=f"{lab_file},{other}")


def test_one_item_of_a_file_is_named_path_colon_name(lab_file):
    assert dict(object_draw(f"{lab_file}:soap_bar:2,apple")) == {"soap_bar": 2, "apple": 1}
    assert objects.one_item(f"ycb,{lab_file}", "soap_bar") == f"{lab_file}:soap_bar"
    assert objects.one_item(f"ycb,{lab_file}", "apple") == "apple"
    with pytest.raises(EnvOptionError, match="has no item 'teapot'; it has soup_twin, soap_bar"):
        EnvOptions(objects=f"{lab_file}:teapot")


def test_per_object_cells_and_the_object_study_name_a_lab_item_by_its_file(lab_file):
    from prosthetic_grasp.experiments.studies.robustness import object_cells
    from prosthetic_grasp.experiments.studies.solvability import object_outcomes

    options = EnvOptions(objects=f"{lab_file},plum")
    cells = object_cells(options)
    assert [c[2] for c in cells] == ["soup_twin", "soap_bar", "plum"]
    assert cells[1][3] == {"objects": f"{lab_file}:soap_bar"} and cells[2][3] == {"objects": "plum"}
    row = object_outcomes(options, "soap_bar", 5)
    assert row["object"] == "soap_bar" and len(row["successes"]) == 48
