"""Touch (`obs_extra="touch"`): how much of a grasp's force the pressure sensors feel, and what reading them costs.

For each hand, its expert's episodes in the paper's world with touch on: the share of the normal force between
hand and object that lands on each touch site, the highest reading, the step at which a sensor first reads, and
the control step's time with and without touch (the same episodes, one after the other, in this process).
Writes docs/data/touch/touch.json.

    python benchmarks/touch.py [--episodes 4] [--out docs/data/touch/touch.json]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.expert.scripted_expert import make_expert

sys.path.insert(0, str(Path(__file__).parent))
from machine import save_record  # noqa: E402

HANDS = {"ours": "paper", "authors": "open"}
"""Each built-in hand and the expert that grasps with it (docs/results.md, "Two hands")."""


def object_force(env: ProstheticGraspEnv) -> float:
    """The total normal force between the hand and the object now (N)."""
    wrench, total = np.zeros(6), 0.0
    for i, _ in env.object_contacts():
        mujoco.mj_contactForce(env.model, env.data, i, wrench)
        total += wrench[0]
    return total


def measure(hand: str, expert: str, episodes: int) -> dict:
    env = ProstheticGraspEnv(hand=hand, obs_extra="touch")
    policy = make_expert(expert)
    felt, total, highest, first, successes = np.zeros(len(env.hand.touch_sites)), 0.0, 0.0, [], 0
    for seed in range(episodes):
        obs, info = env.reset(seed=seed)
        done, step, touched = False, 0, None
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs, info))
            step += 1
            felt += env.scene.touch.contact_forces(env.data)
            total += object_force(env)
            highest = max(highest, float(obs[-len(felt) :].max()))
            if touched is None and obs[-len(felt) :].any():
                touched = step
            done = terminated or truncated
        successes += bool(info["is_success"])
        first.append(touched)
    times = {}
    for name, options in (("without_touch", {}), ("with_touch", {"obs_extra": "touch"})):
        timed = ProstheticGraspEnv(hand=hand, **options)
        steps, start = 0, time.perf_counter()
        for seed in range(episodes):
            obs, info = timed.reset(seed=seed)
            done = False
            while not done:
                obs, _, terminated, truncated, info = timed.step(policy(obs, info))
                steps += 1
                done = terminated or truncated
        times[name] = round(1e6 * (time.perf_counter() - start) / steps, 1)
    return {"hand": hand, "expert": expert, "episodes": episodes, "successes": successes,
            "sites": list(env.hand.touch_sites), "share_of_object_force": [round(float(f / total), 4) for f in felt],
            "share_felt": round(float(felt.sum() / total), 4), "highest_reading_n": round(highest, 2),
            "first_reading_step": first, "us_per_step": times}  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=4, help="episodes of each hand's expert (seeds 0, 1, ...)")
    parser.add_argument("--out", default="docs/data/touch/touch.json")
    args = parser.parse_args()
    rows = []
    for hand, expert in HANDS.items():
        row = measure(hand, expert, args.episodes)
        rows.append(row)
        shares = ", ".join(f"{s} {100 * v:.1f} %" for s, v in zip(row["sites"], row["share_of_object_force"]))
        print(f"{hand} ({expert} expert, {row['successes']}/{args.episodes} grasped): sensors feel "
              f"{100 * row['share_felt']:.0f} % of the hand-object force ({shares}); highest reading "
              f"{row['highest_reading_n']} N; a step costs {row['us_per_step']['with_touch']} us with touch, "
              f"{row['us_per_step']['without_touch']} us without")  # fmt: skip
    save_record(args.out, "python benchmarks/touch.py", hands=rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
