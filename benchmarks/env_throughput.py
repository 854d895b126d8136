"""Environment steps per second against raw `mujoco.mj_step` on the same model and substeps.

Runs expert episodes through the environment and times `env.step`, then replays exactly the same
controls and mocap poses through bare `mujoco.mj_step(model, data, nstep=10)` from the same initial
states, so both do the same physics (same contacts). Prints both rates and their ratio.

    python benchmarks/env_throughput.py [--episodes 20] [--obs-set O0] [--repeats 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.expert.scripted_expert import ScriptedExpert

sys.path.insert(0, str(Path(__file__).parent))
from machine import describe_machine  # noqa: E402


def record_and_time_env(env: ProstheticGraspEnv, episodes: int, seed: int) -> tuple[float, int, list]:
    """Expert episodes; returns seconds spent in env.step, steps, and what a replay needs."""
    expert = ScriptedExpert(n_actions=env.action_space.shape[0])
    spent, steps, episodes_log = 0.0, 0, []
    for ep in range(episodes):
        obs, info = env.reset(seed=seed + ep)
        initial = (
            env.data.qpos.copy(),
            env.data.qvel.copy(),
            env.data.ctrl.copy(),
            env.data.mocap_pos.copy(),
            env.data.mocap_quat.copy(),
        )
        ctrls, mocaps = [], []
        done = False
        while not done:
            action = expert(obs, info)
            t0 = time.perf_counter()
            obs, _, terminated, truncated, info = env.step(action)
            spent += time.perf_counter() - t0
            ctrls.append(env.data.ctrl.copy())
            mocaps.append(env.data.mocap_pos.copy())
            steps += 1
            done = terminated or truncated
        episodes_log.append((initial, ctrls, mocaps))
    return spent, steps, episodes_log


def time_raw(model: mujoco.MjModel, episodes_log: list, nstep: int) -> float:
    """Seconds spent in bare mj_step replaying the same controls."""
    data = mujoco.MjData(model)
    spent = 0.0
    for (qpos, qvel, ctrl, mocap_pos, mocap_quat), ctrls, mocaps in episodes_log:
        mujoco.mj_resetData(model, data)
        data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, ctrl
        data.mocap_pos[:], data.mocap_quat[:] = mocap_pos, mocap_quat
        mujoco.mj_forward(model, data)
        for c, p in zip(ctrls, mocaps):
            t0 = time.perf_counter()
            data.ctrl[:] = c
            data.mocap_pos[:] = p
            mujoco.mj_step(model, data, nstep=nstep)
            spent += time.perf_counter() - t0
    return spent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--obs-set", default="O0")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats; the best of each is kept")
    args = parser.parse_args()
    env = ProstheticGraspEnv(obs_set=args.obs_set)
    best_env, best_raw = np.inf, np.inf
    for _ in range(args.repeats):
        spent_env, steps, log = record_and_time_env(env, args.episodes, seed=0)
        spent_raw = time_raw(env.model, log, env.scene.n_substeps)
        best_env, best_raw = min(best_env, spent_env), min(best_raw, spent_raw)
    env_sps, raw_sps = steps / best_env, steps / best_raw
    print(f"machine: {describe_machine()}")
    print(f"command: python benchmarks/env_throughput.py --episodes {args.episodes} --obs-set {args.obs_set}")
    print(f"control steps per repeat: {steps} ({args.episodes} expert episodes, {env.scene.n_substeps} substeps each)")
    print(f"raw mujoco.mj_step:  {raw_sps:8.0f} steps/s")
    print(f"ProstheticGraspEnv:  {env_sps:8.0f} steps/s")
    print(f"ratio env/raw: {env_sps / raw_sps:.3f} (target >= 0.9)")


if __name__ == "__main__":
    main()
