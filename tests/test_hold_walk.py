"""success="hold": after the lift the wrist bounces as a walking person carries the object; a loose grip slips."""

import numpy as np
import pytest

from prosthetic_grasp.cli import main
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.hold_walk import HOLD_AMPLITUDE, HoldTest, hold_steps
from prosthetic_grasp.env.options import EnvOptionError, EnvOptions
from prosthetic_grasp.env.scene_constants import CONTROL_TIMESTEP
from prosthetic_grasp.env.transport import PathTransport
from prosthetic_grasp.experiments.rollout import run_episode
from prosthetic_grasp.expert.scripted_expert import make_expert


def wrist_heights(env: ProstheticGraspEnv, seed: int) -> tuple[np.ndarray, bool]:
    """The wrist's height at reset and after every step of one `reach`-expert episode, and its success."""
    obs, info = env.reset(seed=seed)
    expert, heights, done = make_expert("reach"), [env.scene.mocap_pos[env.scene.mocap_id][2]], False
    while not done:
        obs, _, terminated, truncated, info = env.step(expert(obs, info))
        heights.append(env.scene.mocap_pos[env.scene.mocap_id][2])
        done = terminated or truncated
    return np.array(heights), info["is_success"]


def test_the_bounce_starts_and_ends_at_rest_with_no_jump_in_position_or_velocity():
    inner = PathTransport(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.1]]), np.tile([1.0, 0, 0, 0], (2, 1)))
    test = HoldTest(inner, lifted_after=1, dt=CONTROL_TIMESTEP)
    z = np.array([test.position[2]] + [test.step()[2] for _ in range(test.n_steps + 5)])
    assert test.finished and test.n_steps == 1 + hold_steps(CONTROL_TIMESTEP)
    assert z[1] == pytest.approx(0.1) and z[-6:] == pytest.approx(np.full(6, 0.1), abs=1e-12)  # rests after
    assert z.max() == pytest.approx(0.1 + 2 * HOLD_AMPLITUDE, abs=1e-4)
    velocity = np.diff(z[1:]) / CONTROL_TIMESTEP  # (m/s) over the bounce and the rest after it
    step_change = np.abs(np.diff(velocity)).max()  # (m/s) the most the velocity changes in one control step
    assert step_change < 0.25 * np.abs(velocity).max()  # a smooth cycle, no jump anywhere: ...
    assert abs(velocity[0]) <= step_change and abs(velocity[test.extra - 1]) <= step_change  # ... nor at its ends


@pytest.mark.parametrize("world", [{}, {"transport": "human"}, {"transport": "human", "user": "waits",
                                                                   "closing_time": 0.8}])  # fmt: skip
def test_the_episode_goes_on_by_the_bounce_after_the_lift(world):
    heights, _ = wrist_heights(ProstheticGraspEnv(**world), 3)
    held, held_ok = wrist_heights(ProstheticGraspEnv(**world, success="hold"), 3)
    n, extra = len(heights), hold_steps(CONTROL_TIMESTEP)
    assert len(held) == n + extra and held[:n] == pytest.approx(heights)  # the same reach, then the walk
    assert held[-1] == pytest.approx(heights[-1]) and (held[n:] >= heights[-1] - 1e-12).all()
    assert np.abs(np.diff(held, 2)).max() < 0.01  # (m per step^2) no jump where the walk begins or ends
    assert ProstheticGraspEnv(**world, success="hold").max_episode_steps == ProstheticGraspEnv(
        **world).max_episode_steps + extra  # fmt: skip


def test_a_firm_grip_holds_through_the_walk_and_the_papers_looser_one_slips():
    lift, hold = ProstheticGraspEnv(), ProstheticGraspEnv(success="hold")
    for name, most in (("reach", 5), ("paper", 1)):  # h_closed 1.0 against the paper's 0.8 (1 of 20 held)
        assert sum(run_episode(lift, make_expert(name), s).success for s in range(5)) == 5
        held = sum(run_episode(hold, make_expert(name), s).success for s in range(5))
        assert held == 5 if name == "reach" else held <= most


def test_an_unknown_success_definition_is_refused_in_one_line(capsys):
    with pytest.raises(EnvOptionError, match="unknown success 'grip'; choose one of lift, hold"):
        EnvOptions(success="grip")
    assert main(["rollout", "--success", "grip"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "choose one of lift, hold" in err
