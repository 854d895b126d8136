"""What this hand can do on each recorded reach: a parameterized family of scripted experts, every member tried
once on every reach (the same grasp point for all members), as the authors' follow-up counted only settings
some member of such a family could solve.

A reach is *solvable* when at least one member grasps and lifts the object on it; the *oracle* success rate
(the best member per reach) is the fraction of solvable reaches: the physical upper bound of this hand with
this closing behaviour on these reaches. `prosthetic-grasp solvable` writes the per-reach table.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.objects import one_item
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.atomic_files import atomic_write_csv
from prosthetic_grasp.experiments.rollout import scored_episode
from prosthetic_grasp.experiments.studies.process_pool import map_in_processes
from prosthetic_grasp.expert import ScriptedExpert
from prosthetic_grasp.expert.scripted_expert import FAMILY

GRASP_POINT_SEED = 70_000_000
"""Reach i of a table is tried at the grasp point of seed GRASP_POINT_SEED + i."""

TABLE_FIELDS = ("reach", "subject", "start_style", "solvable", "expert_success", "members_succeeding", "successes")


def reach_env(options: EnvOptions, reach: str) -> ProstheticGraspEnv:
    """The world of `options` on one recorded reach (every reset replays it)."""
    return ProstheticGraspEnv(options.replace(reach_ids=reach, subjects="", start_styles=""))


def family_successes(env: ProstheticGraspEnv, seed: int) -> list[bool]:
    """One episode of every family member in `env` from `seed` (a diverged episode is a failure)."""
    successes = []
    for member in FAMILY:
        expert = ScriptedExpert(**member, n_actions=env.action_space.shape[0])
        successes.append(scored_episode(env, expert, seed).success)
    return successes


def reach_outcomes(options: EnvOptions, reach: str, seed: int) -> dict[str, Any]:
    """One episode of every family member on `reach` (the grasp point drawn from `seed`, the same for all)."""
    env = reach_env(options, reach)
    successes = family_successes(env, seed)
    recording = env.reaches[0]
    env.close()
    return {"reach": reach, "subject": recording.subject, "start_style": recording.start_style,
            "solvable": any(successes), "expert_success": successes[0], "members_succeeding": sum(successes),
            "successes": "".join("1" if s else "0" for s in successes)}  # fmt: skip


OBJECT_TABLE_FIELDS = ("object", "seed", "solvable", "expert_success", "members_succeeding", "successes")


def object_outcomes(options: EnvOptions, item: str, seed: int) -> dict[str, Any]:
    """One episode of every family member with catalogue item `item` (the reach and the item's yaw drawn from
    `seed`, the same for all members)."""
    env = ProstheticGraspEnv(options.replace(objects=one_item(options.objects, item)))
    successes = family_successes(env, seed)
    env.close()
    flags = "".join("1" if s else "0" for s in successes)
    return {"object": item, "seed": seed, "solvable": any(successes), "expert_success": successes[0],
            "members_succeeding": sum(successes), "successes": flags}  # fmt: skip


def object_table(options: EnvOptions, episodes: int, seed: int = GRASP_POINT_SEED, workers: int = 1,
                 progress: bool = True) -> list[dict[str, Any]]:  # fmt: skip
    """`object_outcomes` of every item `options.objects` names, `episodes` each: episode j of every item at seed
    `seed + j` (the same reaches for every item), on `workers` processes."""
    items = [item.name for item in options.catalogue()]
    if not items:
        raise ValueError("the object study needs objects: --objects ycb or names")
    jobs = [(options, item, seed + j) for item in items for j in range(episodes)]
    bar = tqdm(total=len(jobs), desc="object episodes", unit="ep", disable=not progress)
    try:
        return map_in_processes(object_outcomes, jobs, workers, on_done=lambda index, row: bar.update(1))
    finally:
        bar.close()


def object_summary(rows: Sequence[dict[str, Any]], members: dict[str, int]) -> dict[str, dict[str, Any]]:
    """Per item: episodes, the paper's expert, each named member (`members`: label -> index in FAMILY), and the
    oracle (the best member per episode), each as a rate with its 95 % Wilson interval."""
    from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval

    matrix = member_success(rows)
    out: dict[str, dict[str, Any]] = {}
    for item in dict.fromkeys(r["object"] for r in rows):
        mask = np.array([r["object"] == item for r in rows])
        n = int(mask.sum())
        rates = {"expert": matrix[mask, 0], **{k: matrix[mask, i] for k, i in members.items()},
                 "oracle": matrix[mask].max(1)}  # fmt: skip
        out[item] = {"episodes": n, **{k: {"rate": float(v.mean()), "ci95": list(wilson_interval(int(v.sum()), n))}
                                       for k, v in rates.items()}}  # fmt: skip
    return out


TARGET_SHARE = 0.9
TARGET_MIN_EPISODES = 90
"""An item is a target when the oracle (the best of the family per episode) grasps it in at least TARGET_SHARE of
at least TARGET_MIN_EPISODES episodes: an item the hand itself cannot grasp reliably is no test of a policy."""

TARGET_ITEMS: tuple[str, ...] = (
    "chips_can", "tomato_soup_can", "gelatin_box", "apple", "peach", "orange", "plum", "mug", "tennis_ball",
    "racquetball", "paper_cylinder",
)  # fmt: skip
"""The targets of our hand in the minimum-jerk world: `item_targets` of the pooled tables in docs/data/objects/
(scripts/analyses/object_targets.py; tests/test_object_targets.py holds the two equal). The grid's `target_objects`
cells and the daily-objects issue's per-item targets draw from them; new tables that move an item make a new
grid family and task version, never an edit of this one's."""


def item_targets(tables: Sequence[Sequence[dict[str, Any]]], share: float = TARGET_SHARE,
                 min_episodes: int = TARGET_MIN_EPISODES) -> dict[str, dict[str, Any]]:  # fmt: skip
    """Per item of `solvable --objects` tables pooled (an (item, seed) of a later table replaces the same one of an
    earlier: a re-measured world), in first-seen order: episodes, the oracle's successes and rate with its 95 %
    Wilson interval, and `target` (rate >= `share` over >= `min_episodes` episodes)."""
    from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval

    pooled: dict[tuple[str, int], bool] = {}
    for rows in tables:
        for row in rows:
            pooled[(str(row["object"]), int(row["seed"]))] = str(row["solvable"]) in ("True", "true", "1")
    out: dict[str, dict[str, Any]] = {}
    for item in dict.fromkeys(item for item, _ in pooled):
        outcomes = [v for (name, _), v in pooled.items() if name == item]
        n, k = len(outcomes), sum(outcomes)
        out[item] = {"episodes": n, "oracle_successes": k, "oracle_rate": k / n,
                     "ci95": list(wilson_interval(k, n)), "target": n >= min_episodes and k >= share * n}  # fmt: skip
    return out


def solvability_table(options: EnvOptions, seed: int = GRASP_POINT_SEED, workers: int = 1,
                      progress: bool = True) -> list[dict[str, Any]]:  # fmt: skip
    """`reach_outcomes` of every reach `options` selects (reach i with seed + i), on `workers` processes."""
    if options.transport != "human":
        raise ValueError("solvability is measured on recorded reaches: --transport human")
    reaches = [r.name for r in options.human_reaches()]
    jobs = [(options, name, seed + i) for i, name in enumerate(reaches)]
    bar = tqdm(total=len(jobs), desc="reaches", unit="reach", disable=not progress)
    try:
        return map_in_processes(reach_outcomes, jobs, workers, on_done=lambda index, row: bar.update(1))
    finally:
        bar.close()


def write_table(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """The per-reach table as CSV (atomically); `successes` has one 0/1 per member of FAMILY, in order."""
    atomic_write_csv(path, rows, TABLE_FIELDS)


def write_object_table(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """The per-episode object table as CSV (atomically)."""
    atomic_write_csv(path, rows, OBJECT_TABLE_FIELDS)


def read_table(path: Path) -> list[dict[str, Any]]:
    """A table written by `write_table` or `write_object_table`."""
    with open(path, newline="") as f:
        return [{**r, "solvable": r["solvable"] == "True", "expert_success": r["expert_success"] == "True",
                 "members_succeeding": int(r["members_succeeding"])} for r in csv.DictReader(f)]  # fmt: skip


def member_success(rows: Sequence[dict[str, Any]]) -> np.ndarray:
    """(reaches, members) 0/1 matrix of the table's outcomes."""
    return np.array([[c == "1" for c in r["successes"]] for r in rows], dtype=float)


def summary(rows: Sequence[dict[str, Any]], train_subjects: Sequence[str]) -> dict[str, Any]:
    """Per subject: the paper's expert, the oracle, and the one member best on `train_subjects` (a fixed rule
    chosen without the other subjects' reaches)."""
    matrix = member_success(rows)
    train = np.array([r["subject"] in train_subjects for r in rows])
    best = int(np.argmax(matrix[train].mean(0))) if train.any() else 0
    out: dict[str, Any] = {"best_member": FAMILY[best], "best_member_index": best, "subjects": {}}
    for subject in sorted({r["subject"] for r in rows}):
        mask = np.array([r["subject"] == subject for r in rows])
        out["subjects"][subject] = {
            "reaches": int(mask.sum()), "expert": float(matrix[mask, 0].mean()),
            "oracle": float(matrix[mask].max(1).mean()), "best_member": float(matrix[mask, best].mean()),
            "held_out": subject not in train_subjects,
        }  # fmt: skip
    return out


def summary_markdown(result: dict[str, Any], train_subjects: str) -> str:
    """A `summary` as the lines `prosthetic-grasp solvable` prints: the chosen member, then one row per subject."""
    lines = [f"best single member on subjects {train_subjects}: {result['best_member']}",
             "| subject | reaches | paper expert | best single member | oracle (solvable) |", "|---|---|---|---|---|"]
    for subject, r in result["subjects"].items():
        mark = " (held out)" if r["held_out"] else ""
        lines.append(f"| {subject}{mark} | {r['reaches']} | {r['expert']:.0%} | {r['best_member']:.0%} | "
                     f"{r['oracle']:.0%} |")  # fmt: skip
    return "\n".join(lines)


def object_summary_markdown(result: dict[str, dict[str, Any]]) -> str:
    """An `object_summary` (with members reach and open) as a markdown table, one row per item."""
    lines = ["| object | episodes | paper expert | reach expert | open expert | oracle (best member per episode) |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for item, r in result.items():
        cells = " | ".join(f"{r[k]['rate']:.0%}" for k in ("expert", "reach", "open", "oracle"))
        lines.append(f"| {item} | {r['episodes']} | {cells} |")
    return "\n".join(lines)
