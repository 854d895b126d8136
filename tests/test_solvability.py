"""The per-reach solvability table: a family of scripted experts on each recorded reach."""

import dataclasses
import json

import numpy as np
import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.rollout import run_episode
from prosthetic_grasp.experiments.studies.solvability import FAMILY, reach_outcomes, read_table, summary
from prosthetic_grasp.expert import ScriptedExpert


def test_member_zero_is_the_papers_expert_and_the_family_has_no_repeats():
    paper = {f.name: f.default for f in dataclasses.fields(ScriptedExpert) if f.name != "n_actions"}
    assert FAMILY[0] == paper
    assert len({tuple(sorted(m.items())) for m in FAMILY}) == len(FAMILY) == 48


def test_a_reach_is_tried_by_every_member_at_one_grasp_point():
    outcome = reach_outcomes(EnvOptions(transport="human"), "01_fl_01", seed=5)
    assert len(outcome["successes"]) == len(FAMILY) and outcome["subject"] == "01"
    assert outcome["solvable"] == ("1" in outcome["successes"])
    env = ProstheticGraspEnv(transport="human", reach_ids="01_fl_01")  # the paper's expert, run by hand
    assert (
        run_episode(env, ScriptedExpert(), 5).success == outcome["expert_success"] == (outcome["successes"][0] == "1")
    )


def test_the_best_single_member_is_chosen_without_the_held_out_subjects():
    n = len(FAMILY)
    only = lambda k: "".join("1" if i == k else "0" for i in range(n))  # noqa: E731
    rows = [{"subject": "01", "successes": only(3)}, {"subject": "01", "successes": only(3)},
            {"subject": "02", "successes": only(7)}, {"subject": "02", "successes": only(7)}]  # fmt: skip
    result = summary(rows, train_subjects=["01"])
    assert result["best_member_index"] == 3
    assert result["subjects"]["02"] == {"reaches": 2, "expert": 0.0, "oracle": 1.0, "best_member": 0.0,
                                        "held_out": True}  # fmt: skip


def test_solvable_command_writes_the_table_and_refuses_bad_input(tmp_path, capsys):
    out = tmp_path / "table.csv"
    assert main(["solvable", "--reach-ids", "01_fl_01,02_nr_01", "--out", str(out), "--json"]) == 0
    rows = read_table(out)
    assert [r["reach"] for r in rows] == ["01_fl_01", "02_nr_01"]
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(result["subjects"]) == {"01", "02"}
    assert np.isclose(result["subjects"]["01"]["oracle"], float(rows[0]["solvable"]))
    for argv, needle in ((["--transport", "min_jerk"], "solvable measures recorded reaches"),
                         (["--workers", "999"], "--workers 999 is more than"),
                         (["--out", str(tmp_path / "t.txt")], "must end in .csv"),
                         (["--reaches", str(tmp_path / "none")], "does not exist"),
                         (["--subjects", "09"], "unknown subject 09")):  # fmt: skip
        assert main(["solvable", *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert needle in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("name", ["01_fl_01"])
def test_the_table_rows_are_seeded(name):
    a = reach_outcomes(EnvOptions(transport="human"), name, seed=9)
    b = reach_outcomes(EnvOptions(transport="human"), name, seed=9)
    assert a == b
