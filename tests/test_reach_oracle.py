"""The `oracle` expert: on each shipped recording a member of the expert family that grasped it."""

import csv

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.rollout import run_episode
from prosthetic_grasp.experiments.studies.loso_oracle import expert_member, reach_seeds
from prosthetic_grasp.experiments.studies.solvability import reach_env
from prosthetic_grasp.expert.scripted_expert import FAMILY, ORACLE_TABLE, ScriptedExpert, make_expert


def _rows():
    with open(ORACLE_TABLE, newline="") as f:
        return list(csv.DictReader(f))


def test_each_recording_gets_a_member_that_grasped_it_and_the_reach_expert_where_it_did():
    oracle, reach = make_expert("oracle"), expert_member("reach")
    for row in _rows():
        member = oracle.expert_for({"reach": row["reach"]})
        values = {k: getattr(member, k) for k in FAMILY[0]}
        if row["successes"][reach] == "1" or row["solvable"] == "False":
            assert member == ScriptedExpert.preset("reach")
        else:
            assert row["successes"][FAMILY.index(values)] == "1"
    assert oracle.expert_for({"reach": "a lab's own"}) == ScriptedExpert.preset("reach")
    assert oracle.expert_for({}) == ScriptedExpert.preset("reach")


def test_the_oracle_grasps_a_recording_the_reach_expert_drops():
    """Replayed at the table's grasp point, the member the oracle picks lifts what the `reach` expert does not:
    the environment names the recording in every step's info."""
    reach = expert_member("reach")
    row = next(r for r in _rows() if r["solvable"] == "True" and r["successes"][reach] == "0")
    options = EnvOptions(transport="human")
    seed = reach_seeds(options)[row["reach"]]
    env = reach_env(options, row["reach"])
    assert not run_episode(env, ScriptedExpert.preset("reach"), seed).success
    assert run_episode(env, make_expert("oracle"), seed).success
    _, info = env.reset(seed=seed)
    assert info["reach"] == row["reach"] and env.step(env.action_space.sample() * 0)[4]["reach"] == row["reach"]
    assert "reach" not in ProstheticGraspEnv().reset(seed=0)[1]  # the paper's world names no recording
