"""What one palm-camera control step costs: rendering the image, and the student's inference (ONNX and PyTorch).

    python benchmarks/student_latency.py --run runs/fast-student --calls 2000

Renders the palm camera of O6 (image_size and channels of the run) over the frames of one episode, then
times the exported student on GraspController (ONNX Runtime, one thread) and the PyTorch student, one
observation per call, alternating in rounds so machine noise hits both alike. Prints p50 and p99 in ms.
Target (palm camera issue): student inference p99 <= 5 ms on one core.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.experiments.deployment.export import export_policy
from prosthetic_grasp.experiments.training.trained_policy import DistilledPolicy, load_run_policy
from prosthetic_grasp.runtime import GraspController

sys.path.insert(0, str(Path(__file__).parent))
from machine import describe_machine  # noqa: E402


def percentiles(ns: list[int]) -> str:
    p50, p99 = np.percentile(np.array(ns) / 1e6, [50, 99])
    return f"p50 {p50:6.2f} ms   p99 {p99:6.2f} ms"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", required=True, help="a run directory written by 'prosthetic-grasp distill'")
    p.add_argument("--checkpoint", default="final", help="final (policy.pt) or best (best_policy.pt)")
    p.add_argument("--calls", type=int, default=2000, help="calls per implementation")
    p.add_argument("--rounds", type=int, default=10)
    args = p.parse_args()
    torch.set_num_threads(1)
    student = load_run_policy(args.run, args.checkpoint)
    if not isinstance(student, DistilledPolicy):
        print(f"{args.run} is not a distilled (O6) student", file=sys.stderr)
        return 2
    env = ProstheticGraspEnv(student.env_options)
    observations, render_ns = [], []
    obs, info = env.reset(seed=0)
    done = False
    while not done:
        t0 = time.perf_counter_ns()
        image = env.palm_camera.capture(env.data)  # type: ignore[union-attr]  # O6 has a palm camera
        render_ns.append(time.perf_counter_ns() - t0)
        observations.append({"image": image, "sensed": obs["sensed"]})
        obs, _, term, trunc, info = env.step(student(obs, info))
        done = term or trunc
    with tempfile.TemporaryDirectory() as tmp:
        controller = GraspController(export_policy(student, "onnx", Path(tmp) / "s.onnx"))
        impls = {"GraspController (ONNX Runtime)": controller, "PyTorch student": lambda o: student(o)}
        times: dict[str, list[int]] = {name: [] for name in impls}
        for f in impls.values():
            for o in observations[:50]:
                f(o)
        per_round = args.calls // args.rounds
        for r in range(args.rounds):
            for name, f in impls.items():
                for i in range(per_round):
                    o = observations[(r * per_round + i) % len(observations)]
                    t0 = time.perf_counter_ns()
                    f(o)
                    times[name].append(time.perf_counter_ns() - t0)
        worst = max(float(np.abs(controller(o) - student(o)).max()) for o in observations)
    size = student.env_options.image_size
    print(f"machine: {describe_machine()}, one thread")
    print("command: python benchmarks/student_latency.py " + " ".join(sys.argv[1:]))
    print(f"palm camera, {size} x {size} {student.env_options.image_channels}, {len(render_ns)} frames: "
          f"{percentiles(render_ns)}")  # fmt: skip
    for name, t in times.items():
        print(f"{name:32s} {percentiles(t)}")
    print(f"largest difference ONNX vs PyTorch over {len(observations)} observations: {worst:.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
