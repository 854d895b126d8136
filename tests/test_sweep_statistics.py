"""Statistics over seeds: the bootstrap intervals, and the short cut taken when every resample is the sample."""

import numpy as np
import pytest
from rliable import library as rly
from rliable import metrics

from prosthetic_grasp.experiments.studies.sweep_statistics import (
    difference_interval,
    interval_estimates,
    wilson_interval,
)


def _rliable(scores: dict[str, np.ndarray]) -> dict[str, dict]:
    aggregate = lambda x: np.array([metrics.aggregate_mean(x), metrics.aggregate_iqm(x)])  # noqa: E731
    np.random.seed(0)
    points, cis = rly.get_interval_estimates({k: v.reshape(-1, 1) for k, v in scores.items()}, aggregate, reps=2000)
    return {
        k: {"mean": float(points[k][0]), "mean_ci": [float(c) for c in cis[k][:, 0]],
            "iqm": float(points[k][1]), "iqm_ci": [float(c) for c in cis[k][:, 1]]}
        for k in scores
    }  # fmt: skip


@pytest.mark.parametrize(
    "scores",
    [
        {"RL": np.array([0.3]), "RL+IL": np.array([0.7])},  # one seed
        {"RL": np.array([0.1, 0.1, 0.1]), "RL+IL": np.array([1.0, 1.0])},  # every seed alike
        {"RL": np.array([0.0, 0.2, 0.9, 0.4]), "RL+IL": np.array([1.0, 1.0, 1.0])},  # a bootstrap is drawn
    ],
)
def test_intervals_equal_rliables_whether_or_not_the_bootstrap_is_skipped(scores):
    assert interval_estimates(scores) == _rliable(scores)


def test_intervals_of_seeds_that_differ_are_wider_than_a_point():
    est = interval_estimates({"RL": np.array([0.0, 0.2, 0.9, 0.4])})["RL"]
    assert est["mean_ci"][0] < est["mean"] < est["mean_ci"][1]


def test_wilson_interval_holds_the_rate_and_stays_in_0_1():
    low, high = wilson_interval(9, 10)
    assert 0.0 <= low < 0.9 < high <= 1.0
    assert wilson_interval(10, 10)[1] == 1.0
    for n in range(1, 300):  # exactly 1 and 0 at every size: a perfect record is never below a perfect rule
        assert wilson_interval(n, n)[1] == 1.0 and wilson_interval(0, n)[0] == 0.0
    assert all(np.isnan(wilson_interval(0, 0)))


def test_difference_interval_is_newcombes_method_10():
    # Newcombe (Stat. Med. 17:873, 1998), Table II, example (a): 56/70 - 48/80 = 0.2, interval 0.0524 to 0.3339
    low, high = difference_interval(56, 70, 48, 80)
    assert round(low, 4) == 0.0524 and round(high, 4) == 0.3339
    # a rule that grasped all 64 against 186 of 192: below, but not by more than the difference's interval
    low, high = difference_interval(186, 192, 64, 64)
    assert low < 186 / 192 - 1 < 0 < high
