"""Why the round items are never held: the `object` expert under success="hold" with the walk and without it.

    python scripts/analyses/hold_without_bounce.py --episodes 30 --workers 1 \
        --out docs/data/hold-experts/hold-without-bounce.json

For each target item (solvability.TARGET_ITEMS) alone, the same episodes (the YCB task's seeds) four ways:
- `walk`: success="hold" as it is (env/hold_walk.py: 3.1 cm peak to peak at 1.7 steps/s for 2.36 s);
- `still`: the same 2.36 s after the lift with the wrist standing still (the bounce's amplitude set to zero), so a
  failure there is the grasp's own, not the walk's;
- `walk, noslip` and `still, noslip`: the same with MuJoCo's noslip solver (10 iterations, mjOption.noslip_iterations),
  which removes the slow slip that soft contacts allow under a steady tangential load. A diagnosis, not a world
  of this package: the scene keeps MuJoCo's default (0).
Prints and writes each one's successes with a 95 % Wilson interval.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import prosthetic_grasp.env.hold_walk as hold_walk
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.rollout import scored_episode
from prosthetic_grasp.experiments.studies.process_pool import map_in_processes
from prosthetic_grasp.experiments.studies.solvability import TARGET_ITEMS
from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval
from prosthetic_grasp.expert.scripted_expert import make_expert
from prosthetic_grasp.tasks import TASKS

WAYS = {"walk": (True, 0), "still": (False, 0), "walk, noslip": (True, 10), "still, noslip": (False, 10)}
"""Each way: (the walk's bounce on, noslip iterations)."""
WALK_AMPLITUDE = hold_walk.HOLD_AMPLITUDE


def held(item: str, way: str, seeds: list[int]) -> list[int]:
    """1 for each seed's episode in which the `object` expert still holds `item` at the end, the way `way` says."""
    walk, noslip = WAYS[way]
    hold_walk.HOLD_AMPLITUDE = WALK_AMPLITUDE if walk else 0.0  # (read by hold_walk.bounce at each step)
    env = ProstheticGraspEnv(success="hold", objects=item)
    env.model.opt.noslip_iterations = noslip
    policy = make_expert("object")
    return [int(scored_episode(env, policy, seed).success) for seed in seeds]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    first = TASKS["ProstheticGrasp-YCB-v1"].seed
    seeds = list(range(first, first + args.episodes))
    jobs = [(item, way, seeds) for item in TARGET_ITEMS for way in WAYS]
    results = map_in_processes(held, jobs, args.workers)
    rows = []
    for (item, way, _), wins in zip(jobs, results, strict=True):
        low, high = wilson_interval(sum(wins), len(wins))
        rows.append({"item": item, "way": way, "held": sum(wins), "episodes": len(wins), "ci95": [low, high]})
        print(f"{item:16s} {way:14s} {sum(wins):3d} / {len(wins)}  [{100 * low:.0f}, {100 * high:.0f}] %")
    if args.out:
        atomic_write_text(args.out, json.dumps({"expert": "object", "seeds": [seeds[0], seeds[-1]], "rows": rows},
                                               indent=1) + "\n")  # fmt: skip


if __name__ == "__main__":
    main()
