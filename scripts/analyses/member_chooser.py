"""Can what a reach shows choose the family member that grasps it? A k-nearest-neighbour chooser, left one subject
out: for each reach of the held-out subject, the member that grasped most often among the k reaches of the other
seven subjects nearest in the chosen features, scored on that reach's row of the per-reach table.

    python scripts/analyses/member_chooser.py --features causal --distance 0.12
    python scripts/analyses/member_chooser.py --features ending          # what only the reach's end tells (not causal)

Causal features are measured on the recording up to the first sample within `--distance` of the palm's
position at `reached` (the expert's closing distance is 12 cm): time since the start, speed there, its peak
and its mean over the last 0.2 s, acceleration, path length over straight distance, distance at the start,
vertical speed, and the start style. The ending features are the lift's delay after `reached` and the
overshoot past it in the next 30 samples, which no controller can see in time: whether even they would tell the
member. `--offset` adds the episode's grasp-point offset in the table plane (where the reach's
aim misses the object, which the approach shows), drawn as `prosthetic-grasp solvable` drew it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from prosthetic_grasp.env.human_reaches import HumanReach, load_reaches
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.studies.solvability import GRASP_POINT_SEED, member_success, reach_env, read_table

TABLE = Path(__file__).resolve().parents[2] / "docs/data/human-reaches/solvable_reaches.csv"


def causal_features(reach: HumanReach, distance: float) -> list[float]:
    """What the reach shows up to the first sample within `distance` (m) of its position at `reached`."""
    t, x = reach.t, reach.x
    target = x[np.searchsorted(t, reach.phases["reached"])]
    d = np.linalg.norm(x - target, axis=1)
    v = np.gradient(x, t, axis=0)
    speed = np.linalg.norm(v, axis=1)
    start = int(np.searchsorted(t, reach.phases["start"]))
    k = start + int(np.argmax(d[start:] < distance))
    last = (t > t[k] - 0.2) & (t <= t[k])
    path = float(np.sum(np.linalg.norm(np.diff(x[start : k + 1], axis=0), axis=1)))
    return [t[k] - reach.phases["start"], speed[k], speed[start : k + 1].max(), speed[last].mean(),
            np.gradient(speed, t)[k], path / max(d[start], 1e-3), d[start], v[k, 2],
            float(reach.start_style[0] == "f"), float(reach.start_style[1] == "l")]  # fmt: skip


def ending_features(reach: HumanReach) -> list[float]:
    """The lift's delay after `reached` (s) and the overshoot past the `reached` position in 30 samples (m)."""
    i = int(np.searchsorted(reach.t, reach.phases["reached"]))
    overshoot = np.linalg.norm(reach.x[i : i + 30] - reach.x[i], axis=1).max()
    return [reach.phases["top"] - reach.phases["reached"], float(overshoot)]


def grasp_offset(reach: str, seed: int) -> list[float]:
    """The table-plane offset (m) of the recorded path's grasp point from the object's in the episode of `seed`."""
    env = reach_env(EnvOptions(transport="human"), reach)
    _, info = env.reset(seed=seed)
    env.close()
    return list(info["world"]["grasp_point_offset"])


def choose(features: np.ndarray, successes: np.ndarray, subjects: np.ndarray, k: int) -> dict[str, tuple]:
    """Per held-out subject: (chooser's success, the fixed member's success, the oracle) on its reaches."""
    out = {}
    for subject in sorted(set(subjects)):
        train, test = subjects != subject, subjects == subject
        rate = successes[train].mean(0)
        scale = features[train].std(0) + 1e-9
        z = (features - features[train].mean(0)) / scale
        picked = []
        for i in np.flatnonzero(test):
            nearest = np.argsort(np.linalg.norm(z[train] - z[i], axis=1))[:k]
            picked.append(successes[i, np.argmax(successes[train][nearest].mean(0) + 1e-3 * rate)])
        out[subject] = (np.mean(picked), successes[test, rate.argmax()].mean(), successes[test].max(1).mean())
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--table", type=Path, default=TABLE, help="per-reach table (prosthetic-grasp solvable)")
    parser.add_argument("--features", choices=("causal", "ending", "both"), default="causal")
    parser.add_argument("--distance", type=float, default=0.12, help="causal features up to this distance (m)")
    parser.add_argument("--k", default="5,10,20,40", help="neighbours, comma-separated")
    parser.add_argument("--offset", action="store_true", help="add the episode's grasp-point offset")
    parser.add_argument("--seed", type=int, default=GRASP_POINT_SEED, help="the table's --seed (reach i: seed + i)")
    args = parser.parse_args(argv)
    if not args.table.is_file():
        print(f"error: {args.table} is not a file; write it with 'prosthetic-grasp solvable --out {args.table}'",
              file=sys.stderr)  # fmt: skip
        return 2
    rows = read_table(args.table)
    reaches = {r.name: r for r in load_reaches()}
    successes = member_success(rows)
    subjects = np.array([row["subject"] for row in rows])
    features = []
    for i, row in enumerate(rows):
        reach = reaches[row["reach"]]
        causal = causal_features(reach, args.distance) if args.features != "ending" else []
        ending = ending_features(reach) if args.features != "causal" else []
        features.append(causal + ending + (grasp_offset(row["reach"], args.seed + i) if args.offset else []))
    print(f"features: {args.features}" + (f" (up to {args.distance * 100:g} cm)" if args.features != "ending" else "")
          + (" and the grasp-point offset" if args.offset else ""))
    matrix = np.array(features, float)
    for k in (int(v) for v in args.k.split(",")):
        result = choose(matrix, successes, subjects, k)
        folds = " ".join(f"{s} {v[0]:.0%}/{v[1]:.0%}" for s, v in result.items())
        mean = np.mean(list(result.values()), axis=0)
        print(f"k {k}: chooser {mean[0]:.1%}, fixed member {mean[1]:.1%}, oracle {mean[2]:.1%} | per subject, "
              f"chooser/fixed: {folds}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
