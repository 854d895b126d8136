"""Statistics over seeds (rliable: mean and interquartile mean with stratified-bootstrap 95 % intervals)
and the figures of a sweep in the paper's style."""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

SMOOTHING_WINDOW = 15.0  # moving-average window of the paper's Fig. 4, in epochs (its x-axis)
FINAL_TESTS = 3  # a trial's final score: the mean of its last three tests


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate (nan, nan without trials)."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    # At no or every success the bound is exactly 0 or 1 (in floating point, 1 - 1e-16 would put a policy that
    # grasped every reach below a rule that did too).
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)


def difference_interval(k1: int, n1: int, k2: int, n2: int, z: float = 1.96) -> tuple[float, float]:
    """95 % interval of the difference of two independent success rates, k1/n1 - k2/n2 (Newcombe's hybrid score
    interval, his method 10, built from the two Wilson intervals; Stat. Med. 17:873, 1998)."""
    p1, p2 = k1 / n1, k2 / n2
    (l1, u1), (l2, u2) = wilson_interval(k1, n1, z), wilson_interval(k2, n2, z)
    d = p1 - p2
    return (d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2), d + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2))


def _by_setting(rows: list[dict[str, Any]]) -> dict[str, dict[int, list[dict[str, Any]]]]:
    out: dict[str, dict[int, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        out[r["setting"]][r["seed"]].append(r)
    return out


def interval_estimates(scores: dict[str, np.ndarray], reps: int = 2000, seed: int = 0) -> dict[str, dict]:
    """Mean and IQM with 95 % stratified-bootstrap confidence intervals, per setting (scores: (n_seeds,)).

    When every setting's scores are all alike (one seed, or every seed at 0 % or 100 %), every resample is the
    sample itself: the intervals are the point, given without the bootstrap's 2,000 draws per setting.
    """
    from rliable import library as rly
    from rliable import metrics

    aggregate = lambda x: np.array([metrics.aggregate_mean(x), metrics.aggregate_iqm(x)])  # noqa: E731
    columns = {k: v.reshape(-1, 1) for k, v in scores.items()}
    if all(np.all(v == v[0]) for v in columns.values()):
        points = {k: aggregate(v) for k, v in columns.items()}
        cis = {k: np.stack([points[k], points[k]]) for k in columns}
    else:
        np.random.seed(seed)  # rliable draws from NumPy's global generator
        points, cis = rly.get_interval_estimates(columns, aggregate, reps=reps)
    return {
        k: {"mean": float(points[k][0]), "mean_ci": [float(c) for c in cis[k][:, 0]],
            "iqm": float(points[k][1]), "iqm_ci": [float(c) for c in cis[k][:, 1]]}
        for k in scores
    }  # fmt: skip


def summarize(rows: list[dict[str, Any]], settings: list[str]) -> dict[str, dict[str, Any]]:
    """Per setting: final return and success (mean, IQM, 95 % CIs) and agent episodes to 95 % success."""
    grouped = _by_setting(rows)
    final_return, final_success, summary = {}, {}, {}
    for setting in settings:
        seeds = grouped.get(setting, {})
        if not seeds:
            continue
        finals, successes, to_target = [], [], []
        for seed_rows in seeds.values():
            seed_rows = sorted(seed_rows, key=lambda r: r["frames"])
            finals.append(np.mean([r["test_return"] for r in seed_rows[-FINAL_TESTS:]]))
            successes.append(np.mean([r["test_success"] for r in seed_rows[-FINAL_TESTS:]]))
            hit = next((r["agent_episodes"] for r in seed_rows if r["test_success"] >= 0.95), None)
            to_target.append(hit)
        final_return[setting], final_success[setting] = np.array(finals), np.array(successes)
        reached = [e for e in to_target if e is not None]
        summary[setting] = {
            "seeds": len(finals),
            "episodes_to_95": {"reached": len(reached), "median": float(np.median(reached)) if reached else None,
                               "min": min(reached, default=None), "max": max(reached, default=None)},
        }  # fmt: skip
    for name, scores in (("final_return", final_return), ("final_success", final_success)):
        for setting, est in interval_estimates(scores).items():
            summary[setting][name] = est
    return summary


def moving_average(epochs: np.ndarray, x: np.ndarray, window: float = SMOOTHING_WINDOW) -> np.ndarray:
    """Trailing moving average over the tests of the last `window` epochs (with tests every 10 epochs, the
    last two; with a test every epoch, the last 15)."""
    epochs, x = np.asarray(epochs, dtype=float), np.asarray(x, dtype=float)
    return np.array([x[(epochs > e - window) & (epochs <= e)].mean() for e in epochs])


def figure_png(rows: list[dict[str, Any]], settings: list[str], path: Path, title: str) -> None:
    """Test return against epochs, smoothed over 15 epochs, mean over seeds with a 95 % bootstrap band."""
    import matplotlib.pyplot as plt

    from prosthetic_grasp.experiments.plots import MAX_RETURN, save_figure

    grouped = _by_setting(rows)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for setting in settings:
        seeds = grouped.get(setting)
        if not seeds:
            continue
        curves = {}
        for seed, seed_rows in seeds.items():
            seed_rows = sorted(seed_rows, key=lambda r: r["epoch"])
            epochs = [r["epoch"] for r in seed_rows]
            returns = np.array([r["test_return"] for r in seed_rows])
            curves[seed] = dict(zip(epochs, moving_average(np.array(epochs), returns)))
        epochs = sorted(set.intersection(*(set(c) for c in curves.values())))
        if not epochs:
            continue
        values = np.array([[curves[s][e] for s in curves] for e in epochs])  # (epochs, seeds)
        mean = values.mean(axis=1)
        if values.shape[1] > 1:
            est = [interval_estimates({"x": v}, reps=300)["x"]["mean_ci"] for v in values]
            lo, hi = np.array(est).T
        else:
            lo = hi = mean
        (line,) = ax.plot(epochs, mean, label=f"{setting} ({values.shape[1]} seed{'s' if values.shape[1] > 1 else ''})")
        ax.fill_between(epochs, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
    ax.axhline(MAX_RETURN, color="grey", ls=":", lw=1, label=f"paper's maximum ({MAX_RETURN})")
    ax.set_xlabel("epoch (1000 frames)")
    ax.set_ylabel("test return (moving average over 15 epochs)")
    ax.set_ylim(-1, 46)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="best")
    save_figure(fig, path)


def markdown_table(summary: dict[str, dict[str, Any]]) -> str:
    """The summary as a Markdown table: one row per setting (final return, IQM, success, episodes to 95 %)."""
    lines = [
        "| setting | seeds | final test return, mean [95 % CI] | IQM [95 % CI] | final test success, mean [95 % CI] "
        "| reached 95 % | agent episodes to 95 %, median (range) |",
        "|---|---|---|---|---|---|---|",
    ]
    for setting, st in summary.items():
        r, s, e = st["final_return"], st["final_success"], st["episodes_to_95"]
        to_95 = "never" if e["median"] is None else f"{e['median']:g} ({e['min']}-{e['max']})"
        lines.append(
            f"| {setting} | {st['seeds']} | {r['mean']:.1f} [{r['mean_ci'][0]:.1f}, {r['mean_ci'][1]:.1f}] "
            f"| {r['iqm']:.1f} [{r['iqm_ci'][0]:.1f}, {r['iqm_ci'][1]:.1f}] "
            f"| {100 * s['mean']:.0f} % [{100 * s['mean_ci'][0]:.0f}, {100 * s['mean_ci'][1]:.0f}] "
            f"| {e['reached']}/{st['seeds']} | {to_95} |"
        )
    return "\n".join(lines) + "\n"
