"""End-to-end training frames per second: our trainer against Stable-Baselines3 SAC on the same work.

Both train on ProstheticGraspEnv (O0, synergy) with 2 x 256 networks, batch 128, one gradient step per agent
frame after 1000 frames, lr 3e-4, gamma 0.99, tau 0.01, one CPU thread. SB3 has no beta mixing, so, as its
users do, the expert's transitions go into its replay buffer: one expert step per agent step, added with
`replay_buffer.add`. Reports agent frames per second of each, side by side in one run.

    python benchmarks/train_vs_sb3.py [--frames 4000] [--rounds 1]
    python benchmarks/train_vs_sb3.py --to-target 100000 --test-every 2000   # SB3's wall-clock to 95 % success
    python benchmarks/train_vs_sb3.py --to-target 100000 --test-every 2000 --seeds 0 1 2 --preset fast
    # peers at our sizes, and CrossQ (pip install sb3-contrib):
    python benchmarks/train_vs_sb3.py --to-target 100000 --test-every 2000 --seeds 70 71 72 73 74 \
        --peers sb3-h128 crossq-h128 --out runs/vs-peers

With --seeds, each seed runs SB3 and our run of --preset (a setting of benchmarks/learning.py: a preset, or one
of its ablations) side by side, one per core, seed after seed, and prints both learners' frames and minutes to
95 % test success, the medians and their ratio.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.training.config import make_config
from prosthetic_grasp.experiments.training.trainer import TEST_SEED_OFFSET, Trainer
from prosthetic_grasp.expert import ResidualOnExpert, ScriptedExpert

sys.path.insert(0, str(Path(__file__).parent))
import learning  # noqa: E402
from machine import describe_machine  # noqa: E402


def ours(frames: int) -> float:
    config = make_config(frames=frames, test_every_epochs=10**6, checkpoint_every_epochs=10**6)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(config, Path(tmp) / "run")
        t0 = time.perf_counter()
        trainer.run(progress=False)
        return frames / (time.perf_counter() - t0)


PEERS: dict[str, tuple[str, int]] = {
    "sb3": ("sac", 256),  # SB3 SAC at its usual 2 x 256 (the runs before 2026-12-24)
    "sb3-h128": ("sac", 128),  # at the fast preset's 2 x 128
    "crossq-h128": ("crossq", 128),  # sb3-contrib CrossQ (batch renormalization, no target networks), 2 x 128
    "crossq": ("crossq", 0),  # CrossQ at its own defaults (actor 2 x 256, critic 2 x 1024)
    "sb3-h128-residual": ("sac", 128),  # SB3 SAC at 2 x 128 learning a residual on the expert, at lr 1e-4 (fast@4's)
}
"""The peers --peers may name: (algorithm, hidden units per layer; 0 for the library's default)."""
RESIDUAL_PEERS = ("sb3-h128-residual",)
"""Peers that act through ResidualOnExpert (a correction of the expert's command; the expert's transitions enter
their buffer as corrections of zero, as ours do with `residual`), at the fast preset's lr 1e-4."""


def make_peer(peer: str, env: ProstheticGraspEnv, seed: int):  # noqa: ANN201 - an SB3 model
    algo, hidden = PEERS[peer]
    lr = 1e-4 if peer in RESIDUAL_PEERS else 3e-4
    common = dict(learning_rate=lr, buffer_size=1_000_000, batch_size=128, gamma=0.99, train_freq=1,
                  gradient_steps=1, learning_starts=1000, device="cpu", seed=seed)  # fmt: skip
    kwargs = {"net_arch": [hidden, hidden]} if hidden else {}
    if algo == "crossq":
        from sb3_contrib import CrossQ  # pip install sb3-contrib (the SB3 release's own)

        return CrossQ("MlpPolicy", env, policy_kwargs=kwargs, **common)
    from stable_baselines3 import SAC as SB3SAC

    return SB3SAC("MlpPolicy", env, tau=0.01, policy_kwargs=kwargs, **common)


def sb3(frames: int, test_every: int = 0, final_episodes: int = 0, seed: int = 0, peer: str = "sb3",
        save: Path | None = None) -> float:  # fmt: skip
    """A peer's agent frames per second; with `test_every`, also tests like ours and stops at 95 % success."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger

    residual = peer in RESIDUAL_PEERS
    env = ResidualOnExpert(ProstheticGraspEnv()) if residual else ProstheticGraspEnv()
    expert_env = ProstheticGraspEnv()
    expert = ScriptedExpert()
    model = make_peer(peer, env, seed)
    obs, info = expert_env.reset(seed=seed + 1)
    state = {"obs": obs, "info": info}

    class ExpertSteps(BaseCallback):
        """After each agent step, one expert step into the same replay buffer."""

        def _on_step(self) -> bool:
            action = expert(state["obs"], state["info"])
            obs2, r, term, trunc, info = expert_env.step(action)
            buf = self.model.replay_buffer
            stored = np.zeros_like(action) if residual else action  # a residual's expert step: no correction
            buf.add(state["obs"][None], obs2[None], stored[None], np.array([r]), np.array([term]),
                    [{"TimeLimit.truncated": trunc}])  # fmt: skip
            if term or trunc:
                obs2, info = expert_env.reset()
            state["obs"], state["info"] = obs2, info
            if test_every and self.num_timesteps % test_every == 0:
                success = test(lambda o: self.model.predict(o, deterministic=True)[0])
                minutes = (time.perf_counter() - t0) / 60
                print(f"{peer} at {self.num_timesteps} frames, {minutes:.1f} min: test success {success:.0%}",
                      flush=True)
                if success >= 0.95:
                    reached.update(frames=self.num_timesteps, minutes=round(minutes, 2))
                    return False
            return True

    test_env = ResidualOnExpert(ProstheticGraspEnv()) if residual else ProstheticGraspEnv()
    n_tests = [0]
    reached: dict[str, float] = {}

    def test(act) -> float:
        """10 episodes with the mean action on fresh reaches, as our trainer tests."""
        wins = []
        for i in range(10):
            o, _ = test_env.reset(seed=seed + TEST_SEED_OFFSET + 1000 * n_tests[0] + i)
            done = False
            while not done:
                o, _, term, trunc, info = test_env.step(act(o))
                done = term or trunc
            wins.append(info["is_success"])
        n_tests[0] += 1
        return float(np.mean(wins))

    t0 = time.perf_counter()
    model.set_logger(Logger(None, []))  # (SB3's default logger leaves a SB3-<date> folder in /tmp)
    model.learn(total_timesteps=frames, callback=ExpertSteps())
    fps = model.num_timesteps / (time.perf_counter() - t0)
    if save is not None:  # the policy where it stopped, for examples/sb3_controller.py and the benchmark
        save.parent.mkdir(parents=True, exist_ok=True)
        model.save(str(save), exclude=["replay_buffer"])
        print(f"saved {peer}'s model: {save}")
    if final_episodes:
        wins = []
        for i in range(final_episodes):
            o, _ = test_env.reset(seed=10**7 + i)
            done = False
            while not done:
                o, _, term, trunc, info = test_env.step(model.predict(o, deterministic=True)[0])
                done = term or trunc
            wins.append(info["is_success"])
        print(f"{peer}'s policy at that point on {final_episodes} fresh episodes: {np.mean(wins):.0%} success")
        result = {"learner": peer, "seed": seed, "frames_to_target": reached.get("frames"),
                  "minutes_to_target": reached.get("minutes"), "fresh_success": float(np.mean(wins))}  # fmt: skip
        print("result: " + json.dumps(result), flush=True)
    return fps


def ours_to_target(setting: str, seed: int, out: Path) -> dict:
    """Our run of a learning.py setting (run or resumed there): its first test at >= 95 % success, then its best
    policy on 100 fresh episodes."""
    run_dir = learning.run_one(setting, seed, None, out)
    reached = learning.summarize(run_dir)
    return {"learner": f"ours ({setting})", "seed": seed, "frames_to_target": reached["frames_to_target"],
            "minutes_to_target": reached["minutes_to_target"],
            "fresh_success": learning.evaluate(run_dir, 100)["success_rate"]}  # fmt: skip


def sb3_to_target(frames: int, test_every: int, seed: int, out: Path, peer: str = "sb3") -> dict:
    """A peer to 95 % in a process of its own (its result line kept in out/{peer}-seed{seed}.json: run again to
    reuse)."""
    saved = out / f"{peer}-seed{seed}.json"
    if not saved.exists():
        cmd = [sys.executable, __file__, "--to-target", str(frames), "--test-every", str(test_every),
               "--seed", str(seed), "--peers", peer]  # fmt: skip
        lines = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()
        saved.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(saved, next(line for line in lines if line.startswith("result: "))[len("result: "):])
    return json.loads(saved.read_text())


def compare_seeds(args: argparse.Namespace) -> None:
    """Each seed: SB3 and our preset side by side, one per core; then the medians of both."""
    from concurrent.futures import ThreadPoolExecutor

    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for seed in args.seeds:  # every learner of a seed on the two cores, two at a time, then the next seed
        with ThreadPoolExecutor(2) as pool:
            jobs = [pool.submit(sb3_to_target, args.to_target, args.test_every, seed, args.out, peer)
                    for peer in args.peers]  # fmt: skip
            jobs.append(pool.submit(ours_to_target, args.preset, seed, args.out))
            rows += [j.result() for j in jobs]
        print(*(json.dumps(r) for r in rows[-len(jobs):]), sep="\n", flush=True)
    print(f"machine: {describe_machine()}, torch threads 1")
    print("command: python benchmarks/train_vs_sb3.py " + " ".join(sys.argv[1:]))
    medians = {}
    for learner in dict.fromkeys(r["learner"] for r in rows):
        mine_rows = [r for r in rows if r["learner"] == learner]
        minutes = [r["minutes_to_target"] for r in mine_rows]
        frames = [r["frames_to_target"] for r in mine_rows]
        reached = [m for m in minutes if m is not None]
        # a seed that never reached 95 % counts as slower than every seed that did (its budget was spent)
        medians[learner] = float(np.median([m if m is not None else float("inf") for m in minutes]))
        print(f"{learner}: 95 % on {len(reached)}/{len(minutes)} seeds; frames {frames}; minutes {minutes} "
              f"(median {medians[learner]:.2f}); fresh success {[r['fresh_success'] for r in mine_rows]}")  # fmt: skip
    ours_median = medians[f"ours ({args.preset})"]
    best = min(args.peers, key=lambda peer: medians[peer])
    for peer in args.peers:
        print(f"time to 95 %, median {peer} / median ours: {medians[peer] / ours_median:.2f}x")
    print(f"against the best peer ({best}): {medians[best] / ours_median:.2f}x (target >= 3x)")
    summary = {"command": sys.argv[1:], "machine": describe_machine(), "rows": rows, "medians": medians}
    atomic_write_text(args.out / "summary.json", json.dumps(summary, indent=1) + "\n")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=4000)
    p.add_argument("--rounds", type=int, default=1, help="interleaved rounds; the best of each is kept")
    p.add_argument("--to-target", type=int, default=0, metavar="FRAMES",
                   help="instead: train SB3 up to FRAMES, testing as it goes, to 95 %% success")  # fmt: skip
    p.add_argument("--test-every", type=int, default=10_000, help="with --to-target: frames between tests")
    p.add_argument("--seed", type=int, default=0, help="with --to-target: SB3's seed")
    p.add_argument("--seeds", type=int, nargs="+", help="with --to-target: SB3 and ours on each seed, side by side")
    p.add_argument("--preset", default="fast", choices=list(learning.SETTINGS),
                   help="with --seeds: our run, a setting of benchmarks/learning.py (a preset or an ablation)")
    p.add_argument("--out", type=Path, default=Path("runs/benchmark-vs-sb3"), help="with --seeds: where runs go")
    p.add_argument("--save-model", type=Path, default=None,
                   help="with --to-target and one --seed: save the peer's model (SB3 .zip) where it stopped")
    p.add_argument("--peers", nargs="+", default=["sb3"], choices=list(PEERS),
                   help="with --to-target: the peers (sb3: SAC 2 x 256; sb3-h128; crossq-h128; crossq: its defaults; "
                   "sb3-h128-residual: SB3 SAC learning a residual on the expert, as the fast preset does)")
    args = p.parse_args()
    torch.set_num_threads(1)
    if args.to_target and args.seeds:
        compare_seeds(args)
        return
    if args.to_target:
        print(f"machine: {describe_machine()}, torch threads 1")
        print("command: python benchmarks/train_vs_sb3.py " + " ".join(sys.argv[1:]))
        (peer,) = args.peers
        fps = sb3(args.to_target, test_every=args.test_every, final_episodes=100, seed=args.seed, peer=peer,
                  save=args.save_model)
        print(f"{peer} stopped; {fps:.1f} agent frames/s")
        return
    fps_sb3 = fps_ours = 0.0
    for _ in range(args.rounds):
        fps_sb3 = max(fps_sb3, sb3(args.frames))
        fps_ours = max(fps_ours, ours(args.frames))
    print(f"machine: {describe_machine()}, torch threads 1")
    print("command: python benchmarks/train_vs_sb3.py " + " ".join(sys.argv[1:]))
    print(f"Stable-Baselines3 SAC + expert transitions: {fps_sb3:6.1f} agent frames/s")
    print(f"prosthetic-grasp train: {fps_ours:6.1f} agent frames/s")
    print(f"ratio ours/SB3: {fps_ours / fps_sb3:.2f}")


if __name__ == "__main__":
    main()
