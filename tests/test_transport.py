"""The Hoff-Arbib minimum-jerk transport model (paper II-E)."""

import numpy as np
import pytest

from prosthetic_grasp.env.transport import MinimumJerkTransport, hoff_arbib_matrices, min_jerk_profile

DT = 0.02


def _reach(r: float) -> MinimumJerkTransport:
    start = [r * np.cos(0.3), r * np.sin(0.3), 0.10]
    grasp = [0.035, 0.01, 0.08]
    lift = [0.035, 0.01, 0.28]
    return MinimumJerkTransport([start, grasp, lift], [3.0, 2.0], DT)


@pytest.mark.parametrize("r", [0.20, 0.33, 0.45, 0.60])
def test_stays_within_3mm_of_closed_form_min_jerk(r):
    tr = _reach(r)
    worst = max(np.linalg.norm(tr.step() - tr.closed_form(k * DT)) for k in range(1, tr.n_steps + 1))
    assert worst < 0.003


@pytest.mark.parametrize("r", [0.20, 0.45])
def test_ends_each_piece_within_1mm_of_its_target_and_at_rest(r):
    tr = _reach(r)
    for _ in range(150):
        tr.step()
    assert np.linalg.norm(tr.position - tr.waypoints[1]) < 0.001
    assert np.linalg.norm(tr.velocity) < 0.01
    for _ in range(100):
        tr.step()
    assert tr.finished
    assert np.linalg.norm(tr.position - tr.waypoints[2]) < 0.001
    # After the last piece the hand stays put.
    np.testing.assert_array_equal(tr.step(), tr.position)


def test_starts_at_rest_and_moves_monotonically_along_the_line():
    tr = _reach(0.4)
    start, goal = tr.waypoints[0], tr.waypoints[1]
    direction = (goal - start) / np.linalg.norm(goal - start)
    progress = [float((tr.step() - start) @ direction) for _ in range(150)]
    assert progress[0] < 1e-3  # starts slowly: zero initial velocity and acceleration
    assert np.all(np.diff(progress) > -1e-9)


def test_matrices_are_the_papers_controller():
    a, b = hoff_arbib_matrices(2.0)
    np.testing.assert_allclose(a[2], [-60 / 8, -36 / 4, -9 / 2])
    np.testing.assert_allclose(b, [0, 0, 60 / 8])
    assert min_jerk_profile(0.0) == 0.0 and min_jerk_profile(1.0) == 1.0
    assert min_jerk_profile(0.5) == pytest.approx(0.5)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(waypoints=[[0, 0, 0]], durations=[]),
        dict(waypoints=[[0, 0, 0], [1, 0, 0]], durations=[1.0, 2.0]),
        dict(waypoints=[[0, 0], [1, 0]], durations=[1.0]),
        dict(waypoints=[[0, 0, 0], [1, 0, 0]], durations=[0.001]),
    ],
)
def test_bad_arguments_raise(kwargs):
    with pytest.raises(ValueError):
        MinimumJerkTransport(dt=DT, **kwargs)
