"""Closing rules beyond the expert family, tried on every shipped reach (docs/results.md, "Rules beyond the family").

    python scripts/analyses/closing_rules.py '{"tau": [0.0, 0.15, 0.3]}' --workers 2
    python scripts/analyses/closing_rules.py '{"opening_gain": [0.5, 1.0, 1.5, 2.0], "h_open": [0.0, 0.1]}' --workers 2

Each member is the `reach` expert (eq. 5: K 4, fully open, h_closed 1, d_c 0.3, 12 cm) with the given changes:
`tau` (s) also closes once the time to contact, distance over approach speed (the distance's decrease per
control step), is below it (0: off); `opening_gain` is the gain while opening (the `reach` expert's is its K,
4). Reach i is tried at the grasp point of seed GRASP_POINT_SEED + i, as `prosthetic-grasp solvable`, so the
rates compare with its table reach by reach. Prints each member's success per subject and their mean.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import sys
from collections.abc import Mapping
from typing import Any

import numpy as np

from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.env.scene_constants import CONTROL_TIMESTEP
from prosthetic_grasp.experiments.rollout import scored_episode
from prosthetic_grasp.experiments.studies.process_pool import map_in_processes
from prosthetic_grasp.experiments.studies.solvability import GRASP_POINT_SEED, reach_env
from prosthetic_grasp.expert.scripted_expert import ScriptedExpert


class Rule:
    """The `reach` expert with a time-to-contact trigger (`tau`, s) and its own opening gain."""

    def __init__(self, tau: float = 0.0, opening_gain: float | None = None, **changes: float) -> None:
        self.expert = dataclasses.replace(ScriptedExpert.preset("reach"), **changes)
        self.tau = tau
        self.opening_gain = self.expert.gain if opening_gain is None else opening_gain
        self.previous: float | None = None

    def __call__(self, obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
        d = info["distance"]
        if info["time"] == 0.0:  # a new episode
            self.previous = None
        speed = 0.0 if self.previous is None else (self.previous - d) / CONTROL_TIMESTEP
        self.previous = d
        e = self.expert
        closing = e.is_closing(info) or (self.tau > 0 and speed > 0.05 and d / speed < self.tau)
        target, gain = (e.h_closed, e.gain) if closing else (e.h_open, self.opening_gain)
        return np.full(1, np.clip(gain * (target - info["closure"]), -1.0, 1.0), dtype=np.float32)


def reach_successes(reach: str, seed: int, members: list[dict[str, float]]) -> list[bool]:
    """One episode of every member on `reach` at grasp-point seed `seed` (a diverged episode fails)."""
    env = reach_env(EnvOptions(transport="human"), reach)
    out = []
    for member in members:
        out.append(scored_episode(env, Rule(**member), seed).success)
    env.close()
    return out


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("grid", help='JSON: parameter -> values, e.g. {"tau": [0.0, 0.3]}')
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args(argv)
    grid = json.loads(args.grid)
    members = [dict(zip(grid, values)) for values in itertools.product(*grid.values())]
    reaches = EnvOptions(transport="human").human_reaches()
    jobs = [(r.name, GRASP_POINT_SEED + i, members) for i, r in enumerate(reaches)]
    result = np.array(map_in_processes(reach_successes, jobs, args.workers), dtype=float)
    subjects = np.array([r.subject for r in reaches])
    names = sorted(set(subjects))
    print("| member | " + " | ".join(names) + " | mean over subjects |\n|" + "---|" * (len(names) + 2))
    for j, member in enumerate(members):
        per = [result[subjects == s, j].mean() for s in names]
        print(f"| {member} | " + " | ".join(f"{p:.0%}" for p in per) + f" | {np.mean(per):.1%} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
