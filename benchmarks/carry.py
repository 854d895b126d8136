"""The two carries side by side: how closely the palm follows the recorded wrist, how hard it presses on an
obstacle, and what each costs per control step.

Tracking: episodes on recorded reaches with the object moved out of the way and the fingers opening; the
distance (mm) and angle (degrees) between the hand's root and the wrist pose at every control step.
Obstacle: the wrist driven 15 cm down, 5 cm into the table, at 5 cm/s; the largest normal force between the
hand and the table (N). Speed: control steps per second over the tracking episodes.

    python benchmarks/carry.py [--episodes 20]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.transport import PathTransport

sys.path.insert(0, str(Path(__file__).parent))
from machine import describe_machine  # noqa: E402


def tracking(carry: str, episodes: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Distances (m), angles (rad) over `episodes` recorded reaches (seeds 0, 1, ...), and steps per second."""
    env = ProstheticGraspEnv(transport="human", carry=carry)
    distances, angles, steps, spent = [], [], 0, 0.0
    for seed in range(episodes):
        env.reset(seed=seed)
        env.data.qpos[env.scene.obj_qadr : env.scene.obj_qadr + 3] = (2.0, 2.0, env._rest_height)  # out of the way
        mujoco.mj_forward(env.model, env.data)
        d, root, wrist = env.data, env.scene.hand_body, env.scene.mocap_id
        for _ in range(env.episode_steps):
            start = time.perf_counter()
            *_, terminated, truncated, _ = env.step(np.array([-1.0]))
            spent += time.perf_counter() - start
            steps += 1
            distances.append(np.linalg.norm(d.xpos[root] - d.mocap_pos[wrist]))
            angles.append(2 * np.arccos(min(1.0, abs(float(d.xquat[root] @ d.mocap_quat[wrist])))))
            if terminated or truncated:
                break
    return np.array(distances), np.array(angles), steps / spent


def table_push(carry: str) -> float:
    """The largest hand-table normal force (N) while the wrist goes 5 cm into the table."""
    env = ProstheticGraspEnv(carry=carry)
    env.reset(seed=0)
    d = env.data
    start = d.mocap_pos[env.scene.mocap_id].copy()
    path = np.repeat(start[None], 151, axis=0)
    path[:, 2] = np.linspace(start[2], -0.05, 151)
    env.transport = PathTransport(path, np.tile(d.mocap_quat[env.scene.mocap_id], (151, 1)))
    peak = 0.0
    for _ in range(200):
        env.step(np.array([-1.0]))
        peak = max(peak, env.table_force())
    return peak


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20, help="recorded reaches for the tracking figures")
    args = parser.parse_args()
    print(describe_machine())
    print(f"command: python benchmarks/carry.py --episodes {args.episodes}")
    print("| carry | palm-wrist distance, mean / 99th pct / max (mm) | angle, max (deg) | table push, peak (N) "
          "| control steps/s |")  # fmt: skip
    print("|---|---|---|---|---|")
    for carry in ("rigid", "compliant"):
        distances, angles, rate = tracking(carry, args.episodes)
        push = table_push(carry)
        print(f"| {carry} | {1000 * distances.mean():.2f} / {1000 * np.percentile(distances, 99):.2f} / "
              f"{1000 * distances.max():.2f} | {np.degrees(angles.max()):.2f} | {push:.0f} | {rate:.0f} |")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
