"""Learning benchmark: agent episodes and wall-clock to 95 % test success, over seeds, per setting.

Each (setting, seed) is one `prosthetic-grasp train` run directory under --out; a run that exists is
resumed, a finished one is only read, so the benchmark can be stopped and started again. Settings:
  paper       the paper preset (Table II, beta 0.3)
  rl-only     the same with beta 0 (no expert buffer)
  fast        the fast preset (2 x 128 units since 2026-12-17; fast-h256 is the preset before); fast-no-*,
              fast-utd2, fast-bf16, fast-beta*, fast-h* are its ablations (each on the preset of its day: the
              rows of docs/benchmarks.md measured before 2026-12-17 ran at 2 x 256), *-process the same
              with collection in a second process (run those with --workers 1: each takes both cores)

    python benchmarks/learning.py --settings paper rl-only --seeds 0 1 2 --episodes 500 --workers 2
    python benchmarks/learning.py --settings fast --seeds 0 1 2 3 4 --workers 2
    python benchmarks/learning.py --settings fast fast-confirm30 --seeds 50 51 52 53 54 55 56 57 58 59 --final-too
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from machine import describe_machine  # noqa: E402

SETTINGS = {
    "paper": ["--preset", "paper"],
    "rl-only": ["--preset", "paper", "--beta", "0"],
    "twin-alpha": ["--preset", "paper", "--twin-q", "--learn-alpha", "--reward-scale", "1"],
    "fast": ["--preset", "fast"],
    "fast-v3": ["--preset", "fast@3"],  # the fast preset before the residual (until 2026-12-24)
    "fast-v4": ["--preset", "fast@4"],  # the residual without the correction penalty (2026-12-24)
    # fast@4's residual held near its expert where Q is indifferent: a penalty on the squared correction (fast@5 has
    # weight 1; the runs of these settings were made as fast@4 with the flag).
    "fast-corr1": ["--preset", "fast", "--correction-weight", "1"],
    "fast-corr10": ["--preset", "fast", "--correction-weight", "10"],
    "fast-h256": ["--preset", "fast", "--hidden", "256"],  # the fast preset until 2026-12-17
    # Ablations of the fast preset: one part removed, or one added.
    "fast-no-bc": ["--preset", "fast", "--bc-weight", "0"],
    "fast-no-starts": ["--preset", "fast", "--expert-starts", "0"],
    "fast-no-layernorm": ["--preset", "fast", "--critic-layer-norm", "false"],
    "fast-no-twin-alpha": ["--preset", "fast", "--twin-q", "false", "--learn-alpha", "false"],
    "fast-utd2": ["--preset", "fast", "--gradient-steps", "2"],
    "fast-utd4": ["--preset", "fast", "--gradient-steps", "4"],  # LayerNorm critics at 4 updates a frame
    "fast-bf16": ["--preset", "fast", "--bf16"],
    "fast-process": ["--preset", "fast", "--collector", "process"],  # collection in a second process
    "fast-h128": ["--preset", "fast", "--hidden", "128"],  # smaller networks: cheaper updates
    "fast-h64": ["--preset", "fast", "--hidden", "64"],
    "fast-beta0.1": ["--preset", "fast", "--beta", "0.1"],  # less of each batch from the expert buffer
    "fast-beta0.5": ["--preset", "fast", "--beta", "0.5"],
    "fast-h64-process": ["--preset", "fast", "--hidden", "64", "--collector", "process"],
    # The same ablations around 2 x 128 units (the fast preset since 2026-12-17).
    "fast-h128-beta0.1": ["--preset", "fast", "--hidden", "128", "--beta", "0.1"],
    "fast-h128-utd2": ["--preset", "fast", "--hidden", "128", "--gradient-steps", "2"],
    "fast-h128-no-starts": ["--preset", "fast", "--hidden", "128", "--expert-starts", "0"],
    "fast-h128-process": ["--preset", "fast", "--hidden", "128", "--collector", "process"],
    "paper-process": ["--preset", "paper", "--collector", "process"],  # the paper's learner, acting one update behind
    "paper-tested-often": ["--preset", "paper", "--episodes", "200", "--test-every-epochs", "2"],
    # Best-policy selection confirmed on 30 more episodes (issue 43): the same training as `fast`, seed for seed.
    "fast-confirm30": ["--preset", "fast", "--confirm-episodes", "30"],
    # Critics of other kinds inside the one SAC (issue 43): a REDQ-style ensemble of 5 Q critics, and CrossQ's
    # batch-renormalized critics without a target V (replacing LayerNorm).
    "fast-ensemble5": ["--preset", "fast", "--critic-ensemble", "5"],
    "fast-crossq": ["--preset", "fast", "--crossq", "true"],
}
HANDS = {
    "fast-authors": ["--hand", "authors"],
    "fast-three-finger": ["--hand", str(Path(__file__).parent.parent / "tests/data/three_finger")],
    "fast-slow2x": ["--hand", str(Path(__file__).parent.parent / "tests/data/slow_hand")],
    "fast-fast2x": ["--closing-time", "0.785"],
}
"""The fast preset on other hands (issue 43, item 5): the authors', the three-finger test hand, ours declared twice
as slow (tests/data/slow_hand: 3.14 s open to closed) and ours twice as fast (closing_time 0.785 s)."""
SETTINGS |= {name: ["--preset", "fast", *extra] for name, extra in HANDS.items()}
# The same learner as a residual on each hand's own expert (residual=true: the policy's correction of zero is the
# expert); then what keeps it from unlearning an expert that already grasps: stronger cloning and more of each batch
# from D' (corrections of zero) on ours and the slow hand, where it drifted most, and a slower learner on every hand.
SETTINGS |= {f"{name}-residual": ["--preset", "fast", *extra, "--residual", "true"]
             for name, extra in {"fast": [], **HANDS}.items()}  # fmt: skip
SETTINGS |= {f"{name}-residual-{tag}": [*SETTINGS[f"{name}-residual"], *more]
             for name in ("fast", "fast-slow2x")
             for tag, more in (("bc5", ["--bc-weight", "5"]), ("beta0.5", ["--beta", "0.5"]))}  # fmt: skip
SETTINGS |= {f"{name}-residual-lr1e-4": [*SETTINGS[f"{name}-residual"], "--lr", "1e-4"] for name in ("fast", *HANDS)}
# fast@4 with the correction penalty on each hand (fast-corr1 is ours).
SETTINGS |= {f"{name}-corr1": ["--preset", "fast", *extra, "--correction-weight", "1"] for name, extra in HANDS.items()}


def run_one(setting: str, seed: int, episodes: int | None, out: Path) -> Path:
    run_dir = out / f"{setting}-seed{seed}"
    if (run_dir / "policy.pt").exists():
        return run_dir
    cli = [sys.executable, "-m", "prosthetic_grasp.cli", "train", "--no-progress"]
    if (run_dir / "config.json").exists():
        cmd = [*cli, "--resume", str(run_dir)]
    else:
        budget = ["--episodes", str(episodes)] if episodes else []
        cmd = [*cli, *SETTINGS[setting], "--seed", str(seed), *budget, "--out", str(run_dir)]
    subprocess.run(cmd, check=True)
    return run_dir


def summarize(run_dir: Path, target_return: float = 40.0, target_success: float = 0.95) -> dict:
    """First test reaching 95 % success (the issue's target), and the first also reaching return 40."""
    rows = list(csv.DictReader((run_dir / "metrics.csv").open()))
    hit = next((r for r in rows if float(r["test_success"]) >= target_success), None)
    strict = next((r for r in rows if float(r["test_return"]) >= target_return
                   and float(r["test_success"]) >= target_success), None)  # fmt: skip
    last = rows[-1]
    return {
        "run": run_dir.name,
        "episodes_to_target": int(hit["agent_episodes"]) if hit else None,
        "frames_to_target": int(hit["frames"]) if hit else None,
        "minutes_to_target": round(float(hit["wall_time_s"]) / 60, 2) if hit else None,
        "episodes_to_return_40": int(strict["agent_episodes"]) if strict else None,
        "max_test_return": max(float(r["test_return"]) for r in rows),
        "final_test_return": float(last["test_return"]),
        "final_test_success": float(last["test_success"]),
        "episodes": int(last["agent_episodes"]),
        "minutes": round(float(last["wall_time_s"]) / 60, 2),
    }


def evaluate(run_dir: Path, episodes: int, checkpoint: str = "best") -> dict:
    cmd = [sys.executable, "-m", "prosthetic_grasp.cli", "evaluate", str(run_dir), "--checkpoint", checkpoint,
           "--episodes", str(episodes), "--json"]  # fmt: skip
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--settings", nargs="+", default=["paper", "rl-only"], choices=list(SETTINGS))
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=None, help="budget per run (default: the preset's)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--eval-episodes", type=int, default=100)
    p.add_argument("--final-too", action="store_true", help="evaluate the final policy too, on the same episodes")
    p.add_argument("--out", type=Path, default=Path("runs/benchmark-learning"))
    args = p.parse_args()
    jobs = [(s, seed) for s in args.settings for seed in args.seeds]
    with ThreadPoolExecutor(args.workers) as pool:
        run_dirs = list(pool.map(lambda j: run_one(j[0], j[1], args.episodes, args.out), jobs))
    print(f"machine: {describe_machine()}")
    print("command: python benchmarks/learning.py " + " ".join(sys.argv[1:]))
    results = []
    for (setting, seed), run_dir in zip(jobs, run_dirs):
        row = {"setting": setting, "seed": seed, **summarize(run_dir), **{
            f"eval_{k}": v for k, v in evaluate(run_dir, args.eval_episodes).items() if k != "episodes"}}  # fmt: skip
        if args.final_too:  # the final policy on the same fresh episodes, beside the kept best
            final = evaluate(run_dir, args.eval_episodes, "final")
            row |= {"eval_final_success_rate": final["success_rate"], "eval_final_mean_return": final["mean_return"]}
        results.append(row)
        print(json.dumps(row))
    for setting in args.settings:
        eps = [r["episodes_to_target"] for r in results if r["setting"] == setting]
        reached = [e for e in eps if e is not None]
        mins = [r["minutes_to_target"] for r in results if r["setting"] == setting and r["minutes_to_target"]]
        print(f"{setting}: reached test success >= 95 % on {len(reached)}/{len(eps)} seeds; "
              f"episodes to target median {np.median(reached) if reached else float('nan'):.0f} "
              f"(range {min(reached, default=0)}-{max(reached, default=0)}); "
              f"minutes median {np.median(mins) if mins else float('nan'):.2f} "
              f"(range {min(mins, default=0):.2f}-{max(mins, default=0):.2f})")  # fmt: skip
        rows = [r for r in results if r["setting"] == setting]
        if args.final_too:
            best = [r["eval_success_rate"] for r in rows]
            final = [r["eval_final_success_rate"] for r in rows]
            print(f"{setting}: on {args.eval_episodes} fresh episodes, best policy median {np.median(best):.0%} "
                  f"(>= 95 % on {sum(b >= 0.95 for b in best)}/{len(rows)}), final median {np.median(final):.0%} "
                  f"(>= 95 % on {sum(f >= 0.95 for f in final)}/{len(rows)}); best below final on "
                  f"{sum(b < f for b, f in zip(best, final))}; run minutes median "
                  f"{np.median([r['minutes'] for r in rows]):.2f}")  # fmt: skip
    (args.out / f"summary-{'-'.join(args.settings)}.json").write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
