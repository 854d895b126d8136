"""A probe of why small spheres slip out: the grasp point's floor (reach_sampling.MIN_GRASP_HEIGHT) lowered.

    python scripts/analyses/sphere_floor_probe.py --episodes 10 --out docs/data/hold-experts/sphere-floor.json

The `object` expert under success="hold" on the tennis ball and the plum, the YCB task's first seeds, with the palm
centre's lowest grasp height at 5 cm (the package's), 4 cm and 3.5 cm: how many are still held after the walk, and
the largest force between the hand and the table in each episode (N). A diagnosis, not an option of the package.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import prosthetic_grasp.env.reach_sampling as reach_sampling
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.expert.scripted_expert import make_expert
from prosthetic_grasp.tasks import TASKS

FLOORS = (0.05, 0.04, 0.035)  # m
ITEMS = ("tennis_ball", "plum")


def episode(item: str, seed: int) -> tuple[bool, float]:
    """(held at the end, the largest hand-table force of the episode in N)."""
    env = ProstheticGraspEnv(objects=item, success="hold")
    policy = make_expert("object")
    obs, info = env.reset(seed=seed)
    force, done = 0.0, False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        force = max(force, env.table_force())
        done = terminated or truncated
    return bool(info["is_success"]), force


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    first = TASKS["ProstheticGrasp-YCB-v1"].seed
    rows = []
    for floor in FLOORS:
        reach_sampling.MIN_GRASP_HEIGHT = floor
        for item in ITEMS:
            runs = [episode(item, first + i) for i in range(args.episodes)]
            held, force = sum(h for h, _ in runs), max(f for _, f in runs)
            rows.append({"floor_m": floor, "item": item, "held": held, "episodes": len(runs),
                         "max_table_force_n": round(force, 1)})  # fmt: skip
            print(f"floor {100 * floor:.1f} cm  {item:12s} held {held:2d} / {len(runs)}  "
                  f"largest hand-table force {force:.1f} N", flush=True)  # fmt: skip
    if args.out:
        atomic_write_text(args.out, json.dumps({"expert": "object", "success": "hold", "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
