"""One run on both cores: agent frames per second with `--collector inline` (one core) against `--collector
process` (collection in a second process while the learner updates), side by side in one run.

Each round trains the same config once per collector, one after the other (nothing else should run), for
--frames agent frames with no tests or checkpoints in between, and times the whole `Trainer.run` (the second
process's start included) and the part after its first gradient step. Also times two bare update loops at
once against one, which says how much a second busy core slows the first on this machine.

    python benchmarks/collector.py [--preset fast] [--frames 4000] [--rounds 2] [--hidden 256]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch

from prosthetic_grasp.agent.replay_buffer import Batch
from prosthetic_grasp.agent.sac import SAC
from prosthetic_grasp.experiments.training.config import make_config
from prosthetic_grasp.experiments.training.trainer import Trainer, sac_settings

sys.path.insert(0, str(Path(__file__).parent))
from machine import describe_machine  # noqa: E402


def timed_run(preset: str, collector: str, frames: int, hidden: int, run_dir: Path) -> tuple[float, float, int]:
    """(seconds of the whole run, seconds from its first gradient step to its end, gradient steps)."""
    config = make_config(
        preset, seed=0, collector=collector, frames=frames, hidden=hidden, test_every_epochs=10**6,
        checkpoint_every_epochs=10**6, test_episodes=0,
    )  # fmt: skip
    trainer = Trainer(config, run_dir)
    first_update: list[float] = []
    step = trainer._gradient_step

    def marked() -> None:
        if not first_update:
            first_update.append(time.perf_counter())
        step()

    trainer._gradient_step = marked  # type: ignore[method-assign]
    start = time.perf_counter()
    trainer.run(progress=False)
    end = time.perf_counter()
    return end - start, end - first_update[0], trainer.agent.updates


def update_rate(preset: str, hidden: int, steps: int = 150) -> float:
    """Gradient steps per second of the preset's update on a random batch (one thread)."""
    torch.set_num_threads(1)
    config = make_config(preset, hidden=hidden)
    agent = SAC(52, 1, sac_settings(config))
    rng = np.random.default_rng(0)
    obs = rng.standard_normal((128, 52), dtype=np.float32)
    batch = Batch(obs, rng.uniform(-1, 1, (128, 1)).astype(np.float32), rng.random(128).astype(np.float32), obs,
                  np.zeros(128, np.float32), np.arange(128) < 38)  # fmt: skip
    for _ in range(10):
        agent.update(batch)
    start = time.perf_counter()
    for _ in range(steps):
        agent.update(batch)
    return steps / (time.perf_counter() - start)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--preset", default="fast")
    p.add_argument("--frames", type=int, default=4000)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--hidden", type=int, default=256)
    args = p.parse_args()
    print(f"machine: {describe_machine()}")
    print(f"command: python benchmarks/collector.py --preset {args.preset} --frames {args.frames} "
          f"--rounds {args.rounds} --hidden {args.hidden}")  # fmt: skip
    alone = update_rate(args.preset, args.hidden)
    with ProcessPoolExecutor(2) as pool:
        together = list(pool.map(update_rate, [args.preset] * 2, [args.hidden] * 2))
    print(f"update alone {alone:.1f} steps/s; two at once {together[0]:.1f} and {together[1]:.1f} steps/s "
          f"(a busy second core leaves the first {np.mean(together) / alone:.2f} of its speed)")  # fmt: skip
    ratios, steady = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            times = {}
            for collector in ("inline", "process"):
                total, learning, updates = timed_run(args.preset, collector, args.frames, args.hidden,
                                                     Path(tmp) / f"{collector}-{r}")  # fmt: skip
                times[collector] = (total, learning)
                print(f"round {r} {collector:7s}: {args.frames / total:6.1f} frames/s over the run ({total:.1f} s), "
                      f"{updates / learning:6.1f} frames/s after the first update", flush=True)  # fmt: skip
            ratios.append(times["inline"][0] / times["process"][0])
            steady.append(times["inline"][1] / times["process"][1])
    print(f"process / inline speed: {np.median(ratios):.2f}x over whole runs (rounds {np.round(ratios, 2).tolist()}), "
          f"{np.median(steady):.2f}x after the first update ({np.round(steady, 2).tolist()})")  # fmt: skip


if __name__ == "__main__":
    main()
