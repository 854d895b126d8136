"""A pixel-SAC baseline on O6: Stable-Baselines3 SAC (MultiInputPolicy) from the palm camera, for a fixed budget.

What distillation is measured against. SB3's SAC learns from O6 directly (its NatureCNN on the image, an MLP
on the sensed vector), with the scripted expert's transitions added to its replay buffer after every agent
step, as SB3 users add demonstrations (the state-based SB3 comparison of benchmarks/train_vs_sb3.py does the
same). No image augmentation: SB3 has none built in. It is tested every --test-every frames on 10 fresh
episodes with the mean action, and stops at 95 % success or at the budget.

    python benchmarks/pixel_sac.py --frames 10000 --test-every 2000
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.expert import ScriptedExpert

sys.path.insert(0, str(Path(__file__).parent))
from machine import describe_machine  # noqa: E402

TEST_SEED = 40_000_000  # the distillation's test episodes (experiments/training/distill.py)


def batched(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One observation as SB3's buffer holds it: a batch of one, the image channels first (VecTransposeImage)."""
    return {"image": obs["image"].transpose(2, 0, 1)[None], "sensed": obs["sensed"][None]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=10_000, help="agent frames (the budget)")
    p.add_argument("--test-every", type=int, default=2_000, help="frames between tests")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    args = p.parse_args()
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger

    torch.set_num_threads(args.threads)
    print(f"machine: {describe_machine()}, torch threads {args.threads}")
    print("command: python benchmarks/pixel_sac.py " + " ".join(sys.argv[1:]))
    env, expert_env, test_env = (ProstheticGraspEnv(obs_set="O6") for _ in range(3))
    expert = ScriptedExpert()
    model = SAC("MultiInputPolicy", env, learning_rate=3e-4, buffer_size=2 * args.frames + 10, batch_size=128,
                tau=0.01, gamma=0.99, train_freq=1, gradient_steps=1, learning_starts=1000, device="cpu",
                seed=args.seed)  # fmt: skip
    obs, info = expert_env.reset(seed=args.seed + 1)
    state = {"obs": obs, "info": info}
    started = time.perf_counter()

    def test() -> float:
        wins = []
        for i in range(10):
            o, _ = test_env.reset(seed=TEST_SEED + i)
            done = False
            while not done:
                o, _, term, trunc, info = test_env.step(model.predict(o, deterministic=True)[0])
                done = term or trunc
            wins.append(info["is_success"])
        return float(np.mean(wins))

    class ExpertStepsAndTests(BaseCallback):
        def _on_step(self) -> bool:
            action = expert(state["obs"], state["info"])
            obs2, r, term, trunc, info = expert_env.step(action)
            self.model.replay_buffer.add(batched(state["obs"]), batched(obs2), action[None], np.array([r]),
                                         np.array([term]), [{"TimeLimit.truncated": trunc}])  # fmt: skip
            if term or trunc:
                obs2, info = expert_env.reset()
            state["obs"], state["info"] = obs2, info
            if self.num_timesteps % args.test_every == 0:
                success = test()
                minutes = (time.perf_counter() - started) / 60
                print(f"pixel SAC at {self.num_timesteps} frames, {minutes:.1f} min: test success {success:.0%}",
                      flush=True)  # fmt: skip
                if success >= 0.95:
                    return False
            return True

    model.set_logger(Logger(None, []))  # (SB3's default logger leaves a SB3-<date> folder in /tmp)
    model.learn(total_timesteps=args.frames, callback=ExpertStepsAndTests())
    minutes = (time.perf_counter() - started) / 60
    print(f"pixel SAC stopped at {model.num_timesteps} frames after {minutes:.1f} min "
          f"({model.num_timesteps / minutes / 60:.1f} agent frames/s)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
