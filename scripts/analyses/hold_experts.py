"""The scripted experts under both success definitions (docs/differences.md, "A grasp that holds").

    python scripts/analyses/hold_experts.py --episodes 100 --workers 2 --out docs/data/hold-experts/hold.json
    python scripts/analyses/hold_experts.py --objects targets --experts object reach --episodes 30 --workers 2 \
        --out docs/data/hold-experts/hold-items.json

Each expert runs the same episodes with success="lift" (the paper's) and success="hold" (then the walking bounce of
env/hold_walk.py): in the paper's world on the seeds of ProstheticGrasp-Paper-v1's protocol, or with --objects on
each item alone (the YCB task's seeds; `targets`: solvability.TARGET_ITEMS, or comma-separated names). Prints and
writes each one's successes with a 95 % Wilson interval.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.rollout import scored_episode
from prosthetic_grasp.experiments.studies.process_pool import map_in_processes
from prosthetic_grasp.experiments.studies.solvability import TARGET_ITEMS
from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval
from prosthetic_grasp.expert.scripted_expert import make_expert
from prosthetic_grasp.tasks import TASKS

EXPERTS = ("paper", "reach", "open", "member:42")


def successes(expert: str, success: str, seeds: list[int], item: str = "") -> list[int]:
    """1 for each seed's episode the expert grasps under `success` (a diverged episode is a failure), with `item`
    (a catalogue name) in place of the paper's cylinder when given."""
    env, policy = ProstheticGraspEnv(success=success, objects=item), make_expert(expert)
    return [int(scored_episode(env, policy, seed).success) for seed in seeds]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--experts", nargs="+", default=list(EXPERTS))
    parser.add_argument("--objects", default="", help="'targets' or comma-separated items, each on its own")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    items = list(TARGET_ITEMS) if args.objects == "targets" else [i for i in args.objects.split(",") if i]
    first = TASKS["ProstheticGrasp-YCB-v1" if items else "ProstheticGrasp-Paper-v1"].seed
    seeds = list(range(first, first + args.episodes))
    jobs = [(e, s, seeds, item) for item in (items or [""]) for e in args.experts for s in ("lift", "hold")]
    results = map_in_processes(successes, jobs, args.workers)
    rows = []
    for (expert, success, _, item), wins in zip(jobs, results, strict=True):
        low, high = wilson_interval(sum(wins), len(wins))
        where = {"item": item} if item else {}
        rows.append({**where, "expert": expert, "success": success, "successes": sum(wins), "episodes": len(wins),
                     "ci95": [low, high], "per_episode": wins})  # fmt: skip
        print(f"{item or 'cylinder':16s} {expert:10s} {success:4s} {sum(wins):3d} / {len(wins)}  "
              f"[{100 * low:.1f}, {100 * high:.1f}] %")  # fmt: skip
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        world = "minimum-jerk reaches, one item at a time" if items else "the paper's"
        atomic_write_text(args.out, json.dumps({"world": world, "seeds": [seeds[0], seeds[-1]], "rows": rows},
                                               indent=1) + "\n")  # fmt: skip


if __name__ == "__main__":
    main()
