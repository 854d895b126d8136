"""Latency of one measurement -> one command: the exported ONNX controller against the PyTorch policy.

    python benchmarks/controller_latency.py --run runs/benchmark-learning/paper-seed0 --calls 20000

Calls alternate between the implementations in rounds, so machine noise hits both alike. Prints p50, p99
and p99.9 in microseconds. Target (issue 6): the runtime controller's p99 <= 50 us.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from prosthetic_grasp.experiments.deployment.export import export_policy
from prosthetic_grasp.experiments.training.trained_policy import TrainedPolicy
from prosthetic_grasp.runtime import GraspController


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", required=True, help="run directory with best_policy.pt")
    p.add_argument("--calls", type=int, default=20_000, help="calls per implementation")
    p.add_argument("--rounds", type=int, default=20)
    args = p.parse_args()
    torch.set_num_threads(1)
    policy = TrainedPolicy.from_file(Path(args.run) / "best_policy.pt")
    with tempfile.TemporaryDirectory() as tmp:
        path = export_policy(policy, "onnx", Path(tmp) / "p.onnx")
        controller = GraspController(path)
        numpy_controller = GraspController(path, backend="numpy")
        rng = np.random.default_rng(0)
        inputs = rng.normal(size=(256, policy.n_obs))
        impls = {
            "GraspController, ONNX Runtime": controller,
            "GraspController, NumPy": numpy_controller,
            "PyTorch TrainedPolicy": policy,
        }
        times = {name: [] for name in impls}
        per_round = args.calls // args.rounds
        for f in impls.values():  # warm up
            for x in inputs[:200]:
                f(x)
        for r in range(args.rounds):
            for name, f in impls.items():
                out = times[name]
                for i in range(per_round):
                    x = inputs[(r * per_round + i) % len(inputs)]
                    t0 = time.perf_counter_ns()
                    f(x)
                    out.append(time.perf_counter_ns() - t0)
        reference = np.array([policy(x) for x in inputs])
        for name in ("GraspController, ONNX Runtime", "GraspController, NumPy"):
            worst = np.abs(np.array([impls[name](x) for x in inputs]) - reference).max()
            print(f"{name}: largest difference from the PyTorch policy over {len(inputs)} inputs {worst:.1e}")
    print(f"single-measurement latency, {args.calls} calls each, one thread ({policy.n_obs} inputs, "
          f"{policy.config['layers']} x {policy.config['hidden']} units)")  # fmt: skip
    for name, t in times.items():
        p50, p99, p999 = np.percentile(np.array(t) / 1000, [50, 99, 99.9])
        print(f"  {name:40s} p50 {p50:7.1f} us   p99 {p99:7.1f} us   p99.9 {p999:7.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
