"""The benchmark tasks (prosthetic_grasp/tasks.py) and the scorer (`prosthetic-grasp benchmark`)."""

import csv
import json
from dataclasses import fields
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import prosthetic_grasp  # noqa: F401 - registers the tasks
from prosthetic_grasp import tasks as task_registry
from prosthetic_grasp.cli import main
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.studies.benchmark import score_unit, task_cells
from prosthetic_grasp.experiments.studies.controllers import Controller
from prosthetic_grasp.experiments.studies.score_card import ORACLE_DIR
from prosthetic_grasp.experiments.studies.solvability import GRASP_POINT_SEED, reach_outcomes, read_table
from prosthetic_grasp.expert.scripted_expert import EXPERT_PRESETS, member_index
from prosthetic_grasp.tasks import TASKS, Task, task

PINNED = json.loads((Path(__file__).parent / "data" / "tasks.json").read_text())


def definition(t: Task) -> dict:
    options = t.env_options()
    return {"options": json.loads(json.dumps({f.name: getattr(options, f.name) for f in fields(options)})),
            "split": t.split, "train": list(t.train), "held_out": list(t.held_out), "episodes": t.episodes,
            "seed": t.seed, "interval": t.interval, "oracle": t.oracle, "families": list(t.families),
            "cells": {u: json.loads(json.dumps(c[3])) for u, c in task_cells(t).items()}}  # fmt: skip


@pytest.mark.parametrize("task_id", sorted(PINNED))
def test_a_released_task_never_changes(task_id):
    """A changed default that moves a task must become a new version (keep this one, add -v2)."""
    assert task_id in TASKS, f"{task_id} was released and must stay registered"
    now, pinned = definition(TASKS[task_id]), PINNED[task_id]
    defaults = {f.name: f.default for f in fields(EnvOptions)}  # an option added since: at its default, the old world
    changed = {k: (pinned["options"].get(k, defaults[k]), v) for k, v in now["options"].items()
               if pinned["options"].get(k, defaults[k]) != v}  # fmt: skip
    assert not changed, f"{task_id} changed {changed}: register a new version instead"
    assert {k: v for k, v in now.items() if k != "options"} == {k: v for k, v in pinned.items() if k != "options"}


def test_every_task_is_a_gymnasium_id_and_v0_stays_the_papers_world():
    for task_id, t in TASKS.items():
        assert gym.spec(task_id).kwargs == t.options
    assert "ProstheticGrasp-v0" in gym.registry and TASKS["ProstheticGrasp-Paper-v1"].options == {}
    env = gym.make("ProstheticGrasp-Prosthesis-v1")
    assert env.unwrapped.options == TASKS["ProstheticGrasp-Prosthesis-v1"].env_options()
    env.close()
    assert task("reach").id == "ProstheticGrasp-Reach-v1" and task("Paper-Camera-v1").env_options().obs_set == "O6"
    with pytest.raises(ValueError, match="unknown task 'cup'"):
        task("cup")


def test_the_ycb_task_holds_items_out_of_training():
    from prosthetic_grasp.env.catalogue import YCB_ITEMS

    t = TASKS["ProstheticGrasp-YCB-v1"]
    assert set(t.held_out).isdisjoint(t.train) and sorted((*t.train, *t.held_out)) == sorted(YCB_ITEMS)


def test_importing_the_package_stays_light():
    """The runtime imports the package on a controller: registering the tasks must not bring in MuJoCo."""
    import subprocess
    import sys

    code = "import sys, prosthetic_grasp; print('mujoco' in sys.modules, 'torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.split() == ["False",
                                                                                                          "False"]


@pytest.mark.parametrize("table, task_id", [("reach-v1.csv", "ProstheticGrasp-Reach-v1"),
                                            ("prosthesis-v1.csv", "ProstheticGrasp-Prosthesis-v1")])
def test_the_shipped_oracle_tables_are_what_the_family_does_now(table, task_id):
    rows = read_table(ORACLE_DIR / table)
    assert len(rows) == 512
    i = 137  # one reach of subject 03, replayed: every one of the 48 members
    world = TASKS[task_id].env_options()
    assert reach_outcomes(world, rows[i]["reach"], GRASP_POINT_SEED + i)["successes"] == rows[i]["successes"]


@pytest.mark.slow
def test_a_reach_task_scores_each_reach_where_the_oracle_tried_it():
    t = TASKS["ProstheticGrasp-Prosthesis-v1"]
    rows = score_unit(Controller("reach"), t.id, "05")
    oracle = {r["reach"]: r for r in read_table(ORACLE_DIR / t.oracle)}
    member = member_index(EXPERT_PRESETS["reach"])
    assert len(rows) == 64
    assert [r["success"] for r in rows] == [int(oracle[r["episode"]]["successes"][member]) for r in rows]


@pytest.fixture
def tiny_task(monkeypatch):
    """A 4-episode copy of the paper's world, so the scorer's own behaviour is tested in seconds."""
    t = Task("ProstheticGrasp-Tiny-v1", "four episodes of the paper's world", episodes=4)
    monkeypatch.setitem(TASKS, t.id, t)
    monkeypatch.setattr("prosthetic_grasp.experiments.studies.benchmark.SEEDS_A_UNIT", 2)
    return t


def test_benchmark_scores_a_labs_callable_and_resumes(tiny_task, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    Path("lab_controller.py").write_text("import numpy as np\n\ndef keep_open(obs):\n    return -np.ones(1)\n")
    argv = ["benchmark", "lab_controller:keep_open", "--tasks", "Tiny", "--out", "card"]
    assert main(argv) == 0
    card = json.loads(Path("card/score_card.json").read_text())
    (entry,) = card["tasks"]
    assert card["kind"] == "callable" and entry["task"] == tiny_task.id and entry["version"] == 1
    assert entry["n"] == 4 and entry["successes"] == 0 and sum(entry["failures"].values()) == 4
    assert set(entry["units"]) == {"seeds-000", "seeds-002"} and entry["oracle"] is None
    assert "| ProstheticGrasp-Tiny-v1 | 0.0 % [0.0, 49.0] (0/4) |" in capsys.readouterr().out
    units = {p: p.stat().st_mtime_ns for p in Path("card").rglob("seeds-*.csv")}
    Path("card", tiny_task.id, "seeds-002.csv").unlink()  # as if stopped before that unit
    assert main(argv) == 0
    assert [p for p in Path("card").rglob("seeds-*.csv") if units.get(p) == p.stat().st_mtime_ns] == [
        Path("card", tiny_task.id, "seeds-000.csv")]  # fmt: skip
    with Path("card", tiny_task.id, "seeds-002.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 2


def test_benchmark_scores_an_expert(tiny_task, tmp_path):
    assert main(["benchmark", "paper", "--tasks", "Tiny", "--out", str(tmp_path / "card")]) == 0
    assert json.loads((tmp_path / "card" / "score_card.json").read_text())["tasks"][0]["successes"] == 4


@pytest.mark.parametrize("argv, message", [
    (["paper", "--tasks", "cup"], "unknown task 'cup'"),
    (["no_such_module:act"], "cannot import act from no_such_module"),
    (["gripper"], "neither a run directory"),
])  # fmt: skip
def test_benchmark_refuses_what_it_cannot_score_in_one_line(tiny_task, tmp_path, capsys, argv, message):
    assert main(["benchmark", *argv, "--out", str(tmp_path / "card")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "card" / "score_card.json").exists()


def test_an_out_folder_holds_one_controllers_score(tiny_task, tmp_path, capsys):
    out = str(tmp_path / "card")
    assert main(["benchmark", "paper", "--tasks", "Tiny", "--out", out]) == 0
    assert main(["benchmark", "reach", "--tasks", "Tiny", "--out", out]) == 2
    assert "holds the score of paper; use another --out" in capsys.readouterr().err


def test_the_prosthesis_tasks_are_the_prosthesis_world_of_their_release():
    from prosthetic_grasp.env.options import WORLDS

    assert TASKS["ProstheticGrasp-Prosthesis-v1"].options == WORLDS["prosthesis"]  # until the named world moves on
    assert task_registry.REACH_SEED == GRASP_POINT_SEED


def test_a_trained_run_and_its_onnx_export_score_alike(tiny_task, tmp_path, capsys, monkeypatch):
    import torch

    from prosthetic_grasp.agent.networks import TanhGaussianPolicy
    from prosthetic_grasp.agent.normalization import ObservationNormalizer
    from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
    from prosthetic_grasp.experiments.training.config import make_config
    from prosthetic_grasp.experiments.training.trained_policy import policy_payload

    camera = TASKS["ProstheticGrasp-Paper-Camera-v1"]
    two = {tiny_task.id: tiny_task, camera.id: camera}
    monkeypatch.setattr("prosthetic_grasp.experiments.studies.benchmark.TASKS", two)
    torch.manual_seed(0)
    run = tmp_path / "run"
    run.mkdir()
    size = ProstheticGraspEnv().observation_space.shape[0]
    policy = TanhGaussianPolicy(size, 1, hidden=32, layers=2)
    for p in policy.parameters():
        p.data.normal_(0.0, 0.3)
    config = make_config(hidden=32).as_dict()
    torch.save(policy_payload(policy.state_dict(), ObservationNormalizer(size), config), run / "policy.pt")
    assert main(["export", str(run), "--format", "onnx", "--out", str(tmp_path / "p.onnx")]) == 0
    episodes = []
    for i, controller in enumerate((str(run), str(tmp_path / "p.onnx"))):
        assert main(["benchmark", controller, "--tasks", "all", "--out", str(tmp_path / f"card{i}")]) == 0
        card = json.loads((tmp_path / f"card{i}" / "score_card.json").read_text())
        assert [t["task"] for t in card["tasks"]] == [tiny_task.id] and camera.id in card["not_applicable"]
        unit_files = sorted((tmp_path / f"card{i}" / tiny_task.id).glob("*.csv"))
        episodes.append([(r["success"], r["outcome"]) for f in unit_files for r in csv.DictReader(f.open())])
    assert episodes[0] == episodes[1] and len(episodes[0]) == 4
    capsys.readouterr()
    # Named, a task the controller cannot take is refused.
    assert main(["benchmark", str(run), "--tasks", "Paper-Camera", "--out", str(tmp_path / "x")]) == 2
    assert "is a palm-camera task" in capsys.readouterr().err
    # --checkpoint best scores the kept policy (here: one that always opens), in a card of its own.
    for p in policy.parameters():
        p.data.zero_()
    policy.trunk[-1].bias.data[0] = -5.0  # the mean action: fully open
    torch.save(policy_payload(policy.state_dict(), ObservationNormalizer(size), config), run / "best_policy.pt")
    assert main(["benchmark", str(run), "--checkpoint", "best", "--out", str(tmp_path / "card0")]) == 2
    assert "holds the score of" in capsys.readouterr().err  # the final policy's card is not mixed with it
    assert main(["benchmark", str(run), "--checkpoint", "best", "--out", str(tmp_path / "best")]) == 0
    best = json.loads((tmp_path / "best" / "score_card.json").read_text())
    assert best["checkpoint"] == "best" and best["tasks"][0]["successes"] == 0
    assert "its best policy" in (tmp_path / "best" / "score_card.md").read_text()
    assert main(["benchmark", "paper", "--checkpoint", "best", "--out", str(tmp_path / "y")]) == 2
    assert "picks a trained policy's file" in capsys.readouterr().err


def test_the_card_says_which_subjects_a_run_trained_on():
    from prosthetic_grasp.experiments.studies.score_card import task_card

    t = TASKS["ProstheticGrasp-Reach-v1"]
    rows = [{"unit": u, "episode": f"{u}_fl_0{i}", "success": s, "outcome": "success" if s else "knocked over"}
            for u, s in (("01", 1), ("02", 0)) for i in (1, 2)]  # fmt: skip
    card = task_card(t, rows, trained_on={"01"})
    assert card["units"]["02"]["held_out"] and not card["units"]["01"]["held_out"]
    assert card["held_out"]["rate"] == 0.0 and card["trained_on"]["rate"] == 1.0 and card["trained_on_units"] == ["01"]
    assert card["failures"]["knocked over"] == 2 and card["oracle"]["n"] == 4
    everyone = task_card(t, rows, trained_on=set())  # an expert: every subject is held out
    assert all(u["held_out"] for u in everyone["units"].values()) and "held_out" not in everyone


def test_a_leave_one_subject_out_study_is_scored_fold_by_fold(tmp_path, monkeypatch):
    import shutil

    from test_human_loso import ORIGINALS, TINY

    lab = tmp_path / "lab"
    (lab / "meta").mkdir(parents=True)
    for name in ("01_fl_01", "02_nr_03"):
        shutil.copy(ORIGINALS / f"{name}.json", lab)
        shutil.copy(ORIGINALS / "meta" / f"{name}_meta.json", lab / "meta")
    study = tmp_path / "loso"
    assert main(["experiment", "human-loso", "--reaches", str(lab), "--seeds", "1", "--workers", "1", *TINY,
                 "--out", str(study)]) == 0  # fmt: skip
    t = Task("ProstheticGrasp-TinyReach-v1", "two recorded reaches", {"transport": "human",
             "reach_ids": "01_fl_01,02_nr_03"}, split="subjects", seed=task_registry.REACH_SEED,
             oracle="reach-v1.csv")  # fmt: skip
    monkeypatch.setitem(TASKS, t.id, t)
    monkeypatch.setattr("prosthetic_grasp.experiments.studies.benchmark.TASKS", {t.id: t})
    out = tmp_path / "card"
    assert main(["benchmark", str(study), "--tasks", "all", "--out", str(out)]) == 0
    card = json.loads((out / "score_card.json").read_text())
    assert card["kind"] == "human-loso study"
    (entry,) = card["tasks"]
    assert set(entry["units"]) == {"01", "02"} and all(u["held_out"] for u in entry["units"].values())
    rows = [r for f in sorted((out / t.id).glob("*.csv")) for r in csv.DictReader(f.open())]
    assert [(r["unit"], r["policy"]) for r in rows] == [("01", "holdout-01-seed0"), ("02", "holdout-02-seed0")]
    # The same runs as a folder of links (how a lab gathers the students it distilled, one run directory each).
    runs = tmp_path / "runs"
    runs.mkdir()
    for trial in sorted((study / "trials").iterdir()):
        (runs / f"fold-{trial.name[-8:-6]}").symlink_to(trial)
    assert main(["benchmark", str(runs), "--tasks", "all", "--out", str(tmp_path / "card-runs")]) == 0
    again = json.loads((tmp_path / "card-runs" / "score_card.json").read_text())
    assert again["kind"] == "folder of runs" and again["tasks"][0]["units"] == entry["units"]
    rows = [r for f in sorted((tmp_path / "card-runs" / t.id).glob("*.csv")) for r in csv.DictReader(f.open())]
    assert [(r["unit"], r["policy"]) for r in rows] == [("01", "fold-01"), ("02", "fold-02")]


def test_the_robustness_task_scores_the_grid_cell_by_cell():
    t = TASKS["ProstheticGrasp-Robust-v1"]
    from prosthetic_grasp.experiments.studies.benchmark import units

    assert units(t)[0] == "nominal-0" and len(units(t)) == 1 + 3 * len(t.families)
    rows = score_unit(Controller("paper"), t.id, "object_radius-1")
    assert len(rows) == t.episodes and {r["outcome"] for r in rows} <= {"success", "knocked over", "never lifted",
                                                                          "lifted, then dropped"}  # fmt: skip
    assert 0 < sum(r["success"] for r in rows) <= t.episodes


def test_the_papers_expert_scores_on_paper_v1_what_rollout_gives_on_the_same_seeds(tmp_path, capsys):
    t = TASKS["ProstheticGrasp-Paper-v1"]
    assert main(["rollout", "--policy", "expert", "--episodes", str(t.episodes), "--seed", str(t.seed), "--json"]) == 0
    rollout = json.loads(capsys.readouterr().out)
    assert main(["benchmark", "paper", "--tasks", "Paper-v1", "--workers", "2", "--out", str(tmp_path / "c")]) == 0
    (entry,) = json.loads((tmp_path / "c" / "score_card.json").read_text())["tasks"]
    assert entry["rate"] == rollout["success_rate"] and entry["n"] == t.episodes


def test_a_labs_callable_with_a_wrong_action_is_refused_before_any_episode(tiny_task, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    Path("lab_two.py").write_text("import numpy as np\n\ndef act(obs):\n    return np.zeros(2)\n")
    assert main(["benchmark", "lab_two:act", "--tasks", "Tiny", "--out", "card"]) == 2
    err = capsys.readouterr().err
    assert "returned [0.0, 0.0] (shape (2,))" in err and "takes 1 finite value(s)" in err
    assert not Path("card").exists()


def test_a_crash_inside_a_labs_callable_names_the_episode_and_leaves_no_score_card(tiny_task, tmp_path, monkeypatch,
                                                                                    capsys):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    Path("lab_crash.py").write_text("import numpy as np\n\ncalls = [0]\n\ndef act(obs):\n    calls[0] += 1\n"
                                    "    if calls[0] > 600:\n        raise RuntimeError('sensor unplugged')\n"
                                    "    return -np.ones(1)\n")  # fmt: skip
    assert main(["benchmark", "lab_crash:act", "--tasks", "Tiny", "--out", "card"]) == 1
    err = capsys.readouterr().err
    assert "RuntimeError: sensor unplugged" in err and 'lab_crash.py", line 8, in act' in err
    assert "failed on ProstheticGrasp-Tiny-v1, unit seeds-" in err and "episode seed 9000000" in err
    assert not Path("card/score_card.json").exists() and len(list(Path("card").rglob("seeds-*.csv"))) == 1


def test_the_docs_task_page_is_the_registry():
    from prosthetic_grasp.tasks import tasks_markdown

    page = Path(__file__).resolve().parents[1] / "docs" / "tasks.md"
    assert page.read_text() == tasks_markdown(), "run python scripts/write_tasks_page.py"


def test_the_shipped_example_of_a_labs_controller_is_scored_from_the_repository(tiny_task, tmp_path, monkeypatch):
    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    out = tmp_path / "card"
    assert main(["benchmark", "examples.lab_controller:act", "--tasks", "Tiny", "--out", str(out)]) == 0
    (entry,) = json.loads((out / "score_card.json").read_text())["tasks"]
    assert entry["n"] == 4 and entry["successes"] >= 3  # the paper's world: it closes in time (91 of 100 seeds)


@pytest.mark.slow
def test_the_scorer_runs_its_units_on_ray_too(tmp_path):
    pytest.importorskip("ray")
    for engine in ("local", "ray"):
        argv = ["benchmark", "paper", "--tasks", "Paper-v1", "--workers", "2", "--engine", engine]
        assert main([*argv, "--out", str(tmp_path / engine)]) == 0
    local, ray = (json.loads((tmp_path / e / "score_card.json").read_text())["tasks"] for e in ("local", "ray"))
    assert local == ray


def test_the_sb3_example_controller_acts_on_state_observations_with_or_without_touch(monkeypatch):
    pytest.importorskip("stable_baselines3")
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1]))
    from examples import sb3_controller
    from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv

    for world in ("ProstheticGrasp-Paper-v1", "ProstheticGrasp-Prosthesis-v1"):
        obs, _ = ProstheticGraspEnv(TASKS[world].env_options()).reset(seed=0)
        action = np.asarray(sb3_controller.act(obs))
        assert action.shape == (1,) and np.all(np.abs(action) <= 1)


def test_the_ycb_oracle_table_is_the_familys_outcome_on_the_tasks_own_episodes():
    from prosthetic_grasp.experiments.studies.solvability import object_outcomes

    t = TASKS["ProstheticGrasp-YCB-v1"]
    rows = read_table(ORACLE_DIR / t.oracle)
    assert len(rows) == 30 * 20 and {int(r["seed"]) for r in rows} == set(range(t.seed, t.seed + t.episodes))
    row = next(r for r in rows if r["object"] == "mug" and int(r["seed"]) == t.seed + 7)
    assert object_outcomes(t.env_options(), "mug", t.seed + 7)["successes"] == row["successes"]
