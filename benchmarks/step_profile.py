"""Where a training run's wall-clock goes: gradient steps, environment steps, acting, tests, checkpoints.

Trains a preset (default: the fast one, its confirmation tests included) for a budget in one process, with
timers around the parts of Algorithm 1's loop, and prints each part's exclusive time (its own, less the timed parts
it calls) and share.
What no timer covers (the loop, the replay buffers' writes, the records) is "the rest".

    python benchmarks/step_profile.py [--preset fast] [--episodes 40] [--seed 0] [--json F]
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

from prosthetic_grasp.agent.replay_buffer import sample_mixed
from prosthetic_grasp.agent.sac import SAC
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.experiments.training import trainer as trainer_module
from prosthetic_grasp.experiments.training.config import make_config
from prosthetic_grasp.experiments.training.trainer import Trainer

sys.path.insert(0, str(Path(__file__).parent))
from machine import describe_machine  # noqa: E402


class Timers:
    """Exclusive seconds per part: a part's time less that of the timed parts it calls."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.stack: list[list[float]] = []  # [start, time of timed children] per open part

    def wrap(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(fn)
        def timed(*args: Any, **kwargs: Any) -> Any:
            label = f"test: {name}" if name != "tests" and any(s[2] == "tests" for s in self.stack) else name
            frame = [time.perf_counter(), 0.0, name]
            self.stack.append(frame)  # type: ignore[arg-type]
            try:
                return fn(*args, **kwargs)
            finally:
                self.stack.pop()
                total = time.perf_counter() - frame[0]  # type: ignore[operator]
                self.seconds[label] += total - frame[1]  # type: ignore[operator]
                self.calls[label] += 1
                if self.stack:
                    self.stack[-1][1] += total

        return timed


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--preset", default="fast")
    p.add_argument("--episodes", type=int, default=40, help="agent episodes to train")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=Path, help="also write the figures here")
    args = p.parse_args()
    timers = Timers()
    parts = [(SAC, "update", "gradient step: SAC.update"), (ProstheticGraspEnv, "step", "environment step"),
             (ProstheticGraspEnv, "reset", "environment reset"), (Trainer, "_policy_action", "acting (policy)"),
             (Trainer, "score", "tests"), (Trainer, "save", "checkpoint")]  # fmt: skip
    for owner, attr, name in parts:
        setattr(owner, attr, timers.wrap(name, getattr(owner, attr)))
    # The minibatch draw is imported by name into the trainer: wrap it there.
    trainer_module.sample_mixed = timers.wrap("minibatch draw", sample_mixed)  # type: ignore[attr-defined]
    config = make_config(preset=args.preset, seed=args.seed, episodes=args.episodes)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(config, Path(tmp) / "run")
        t0 = time.perf_counter()
        trainer.run(progress=False)
        wall = time.perf_counter() - t0
    measured = sum(timers.seconds.values())
    rows = sorted(timers.seconds.items(), key=lambda kv: -kv[1]) + [("the rest", wall - measured)]
    print(f"machine: {describe_machine()}")
    print("command: python benchmarks/step_profile.py " + " ".join(sys.argv[1:]))
    print(f"preset {args.preset}: {trainer.agent_episodes} agent episodes, {trainer.frames} agent frames, "
          f"{trainer.agent.updates} gradient steps in {wall:.1f} s")  # fmt: skip
    print(f"{'part':34s} {'seconds':>8s} {'share':>6s} {'calls':>7s} {'us/call':>8s}")
    for name, s in rows:
        n = timers.calls.get(name, 0)
        per = f"{1e6 * s / n:8.0f}" if n else ""
        print(f"{name:34s} {s:8.2f} {100 * s / wall:5.1f}% {n:7d} {per}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        out = {"machine": describe_machine(), "command": sys.argv[1:], "wall_s": wall, "frames": trainer.frames,
               "updates": trainer.agent.updates,
               "parts": {n: {"seconds": s, "calls": timers.calls.get(n, 0)} for n, s in rows}}  # fmt: skip
        args.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
