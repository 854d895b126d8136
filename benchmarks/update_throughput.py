"""Gradient steps per second of our SAC update against a bare eager PyTorch loop of the same networks and batch.

Both sides do the same work per step on the same shapes (obs 52, action 1, 2 x 256, batch 128, one CPU
thread): V, Q and policy forward and backward, one Adam step each, the Polyak update. The bare loop is
written the plain way (three backward passes, no project code). Runs interleaved rounds and keeps the best.

    python benchmarks/update_throughput.py [--steps 300] [--rounds 3] [--twin]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from prosthetic_grasp.agent.replay_buffer import Batch
from prosthetic_grasp.agent.sac import SAC
from prosthetic_grasp.experiments.training.config import bf16_supported, make_config
from prosthetic_grasp.experiments.training.trainer import sac_settings

sys.path.insert(0, str(Path(__file__).parent))
from machine import describe_machine, gemm_rate  # noqa: E402

N_OBS, N_ACT, BATCH = 52, 1, 128


def mlp(n_in: int, n_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(n_in, 256), nn.ReLU(), nn.Linear(256, 256), nn.ReLU(), nn.Linear(256, n_out))


def bare_loop(steps: int, batch: Batch) -> float:
    """Plain SAC-v1 update, written inline; returns steps per second."""
    v, v_targ, q, pi = mlp(N_OBS, 1), mlp(N_OBS, 1), mlp(N_OBS + N_ACT, 1), mlp(N_OBS, 2 * N_ACT)
    v_targ.load_state_dict(v.state_dict())
    opts = [torch.optim.Adam(m.parameters(), lr=3e-4, fused=True) for m in (v, q, pi)]
    s, a, r, s2, d = (torch.as_tensor(x) for x in batch[:5])

    def step() -> None:
        mean, log_std = pi(s).chunk(2, -1)
        log_std = log_std.clamp(-20, 2)
        noise = torch.randn_like(mean)
        u = mean + log_std.exp() * noise
        new_a = torch.tanh(u)
        logp = (-0.5 * noise**2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        logp = logp - (2 * (math.log(2) - u - nn.functional.softplus(-2 * u))).sum(-1)
        q_new = q(torch.cat([s, new_a], -1)).squeeze(-1)
        loss_v = 0.5 * (v(s).squeeze(-1) - (q_new - logp).detach()).pow(2).mean()
        with torch.no_grad():
            target = 5.0 * r + 0.99 * (1 - d) * v_targ(s2).squeeze(-1)
        loss_q = 0.5 * (q(torch.cat([s, a], -1)).squeeze(-1) - target).pow(2).mean()
        loss_pi = (logp - q_new).mean()
        for o in opts:
            o.zero_grad()
        loss_v.backward()
        loss_q.backward(retain_graph=True)
        q.requires_grad_(False)
        loss_pi.backward()
        q.requires_grad_(True)
        for o in opts:
            o.step()
        with torch.no_grad():
            for p, tp in zip(v.parameters(), v_targ.parameters()):
                tp.mul_(0.99).add_(p, alpha=0.01)

    for _ in range(20):
        step()
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    return steps / (time.perf_counter() - t0)


def ours(steps: int, batch: Batch, twin: bool, bf16: bool = False) -> float:
    agent = SAC(N_OBS, N_ACT, sac_settings(make_config(twin_q=twin, learn_alpha=twin, bf16=bf16)))  # 2 x 256
    for _ in range(20):
        agent.update(batch)
    t0 = time.perf_counter()
    for _ in range(steps):
        agent.update(batch)
    return steps / (time.perf_counter() - t0)


def matmul_limit(steps: int) -> tuple[float, float]:
    """FLOPs of one update's matrix products and the steps/s they allow at this CPU's measured GEMM speed."""
    h = 256
    fwd = lambda n_in, n_out: 2 * BATCH * (n_in * h + h * h + h * n_out)  # noqa: E731
    # forward + backward (2x forward) for V, Q(s,a), Q(s,pi), policy; forward only for the target V.
    flops = 3 * (fwd(N_OBS, 1) + 2 * fwd(N_OBS + N_ACT, 1) + fwd(N_OBS, 2 * N_ACT)) + fwd(N_OBS, 1)
    gflops = gemm_rate(BATCH, h) / 1e9
    return flops, gflops * 1e9 / flops


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--twin", action="store_true", help="time our update with twin Q and a learned temperature")
    args = p.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    batch = Batch(
        rng.standard_normal((BATCH, N_OBS)).astype(np.float32), rng.uniform(-1, 1, (BATCH, N_ACT)).astype(np.float32),
        (rng.uniform(size=BATCH) < 0.2).astype(np.float32), rng.standard_normal((BATCH, N_OBS)).astype(np.float32),
        np.zeros(BATCH, np.float32),
    )  # fmt: skip
    best_bare, best_ours, best_bf16 = 0.0, 0.0, 0.0
    for _ in range(args.rounds):
        best_bare = max(best_bare, bare_loop(args.steps, batch))
        best_ours = max(best_ours, ours(args.steps, batch, args.twin))
        if bf16_supported():
            best_bf16 = max(best_bf16, ours(args.steps, batch, args.twin, bf16=True))
    flops, limit = matmul_limit(args.steps)
    print(f"machine: {describe_machine()}, torch threads 1")
    print("command: python benchmarks/update_throughput.py " + " ".join(sys.argv[1:]))
    print(f"bare eager PyTorch update: {best_bare:7.1f} steps/s")
    variant = " (twin Q, learned alpha)" if args.twin else ""
    print(f"our SAC update{variant} (agent/sac.py): {best_ours:7.1f} steps/s")
    if best_bf16:
        print(f"our SAC update{variant} with --bf16: {best_bf16:7.1f} steps/s")
    print(f"matrix-product limit ({flops / 1e6:.0f} MFLOP per update at the measured GEMM rate): {limit:7.1f} steps/s")
    print(f"ratio ours/bare: {best_ours / best_bare:.2f}; bf16/bare: {best_bf16 / best_bare:.2f}; "
          f"ours/limit: {best_ours / limit:.2f} (target >= 0.6)")  # fmt: skip


if __name__ == "__main__":
    main()
