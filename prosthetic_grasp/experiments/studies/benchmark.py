"""Score any controller on the registered tasks (`prosthetic-grasp benchmark`): a score card in JSON and Markdown.

A controller (studies/controllers.py) is a run directory of `train` or `distill`, a `human-loso` experiment folder
or a folder of runs (each subject scored by the policies that held it out: the reach tasks' leave-one-subject-out
protocol), an ONNX file of `export`, a Python callable given as `module:function` (observation in, action out: a
lab's own controller, no training code of ours), or a built-in expert's name. Each task (prosthetic_grasp/tasks.py)
is cut into units (a subject of a reach task, an item, or 25 seeds of a world), each unit's episodes are written to
`OUT/<task id>/<unit>.csv` as it finishes, and a unit already there is kept: a stopped benchmark resumes. Units run
in parallel on the process pool, or on Ray.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from prosthetic_grasp import __version__
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.atomic_files import atomic_write_csv, atomic_write_text
from prosthetic_grasp.experiments.rollout import Policy, scored_episode
from prosthetic_grasp.experiments.studies.controllers import (
    STUDY_KINDS,
    BenchmarkError,
    Controller,
    ControllerCrashed,
    check_input_size,
    probe,
)
from prosthetic_grasp.experiments.studies.human_loso import held_out_episodes
from prosthetic_grasp.experiments.studies.process_pool import map_in_processes
from prosthetic_grasp.experiments.studies.robustness import Cell, cell_env, grid_cells
from prosthetic_grasp.experiments.studies.score_card import card_markdown, task_card
from prosthetic_grasp.experiments.studies.solvability import GRASP_POINT_SEED
from prosthetic_grasp.experiments.training.manifest import write_manifest
from prosthetic_grasp.tasks import REACH_SEED, TASKS, Task, task

assert REACH_SEED == GRASP_POINT_SEED, "a reach task's episodes are the oracle's"
UNIT_FIELDS = ("unit", "policy", "episode", "seed", "success", "outcome")
"""A unit's rows: `policy` names the run that held the subject out for a study (empty otherwise)."""
SEEDS_A_UNIT = 25


def units(t: Task) -> list[str]:
    """How a task is cut: its subjects, its items, or its seeds in chunks of SEEDS_A_UNIT."""
    world = t.env_options()
    if t.split == "subjects":
        return sorted({r.subject for r in world.human_reaches()})
    if t.split == "objects":
        return [*t.train, *t.held_out]
    if t.split == "cells":
        return [f"{family}-{level}" for family, level, _, _ in grid_cells(t.families)]
    return [f"seeds-{i:03d}" for i in range(0, t.episodes, SEEDS_A_UNIT)]


def task_cells(t: Task) -> dict[str, Cell]:
    """A grid task's cells by unit name."""
    return {f"{c[0]}-{c[1]}": c for c in grid_cells(t.families)}


def score_unit(controller: Controller, task_id: str, unit: str) -> list[dict[str, Any]]:
    """The episodes of one unit: rows of UNIT_FIELDS."""
    t = TASKS[task_id]
    world = controller.world(t)
    if controller.kind in STUDY_KINDS:
        from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

        policies: list[tuple[str, Policy]] = [(n, load_run_policy(run, controller.checkpoint))
                                              for n, run in controller.fold_policies(unit)]  # fmt: skip
    else:
        policies = [("", controller.policy(world))]
    try:
        return _unit_rows(t, unit, world, policies)
    except ControllerCrashed as crash:
        raise ControllerCrashed(f"{controller.spec} failed on {task_id}, unit {unit}, {crash}") from None


def _unit_rows(t: Task, unit: str, world: EnvOptions, policies: list[tuple[str, Policy]]) -> list[dict[str, Any]]:
    if t.split == "subjects":  # (a study with no fold holding `unit` out gives no rows: the card leaves it out)
        return [{"unit": unit, "policy": name, "episode": r["reach"], "seed": REACH_SEED, "success": r["success"],
                 "outcome": r["outcome"]} for name, policy in policies
                for r in held_out_episodes(policy, world, unit)]  # fmt: skip
    ((_, policy),) = policies
    seeds = range(t.seed, t.seed + t.episodes)
    if t.split == "objects":
        env = ProstheticGraspEnv(world.replace(objects=unit))
    elif t.split == "cells":
        env = cell_env(world, task_cells(t)[unit])
    else:
        start = t.seed + int(unit.removeprefix("seeds-"))
        seeds = range(start, min(start + SEEDS_A_UNIT, t.seed + t.episodes))
        env = ProstheticGraspEnv(world)
    rows = []
    for i, seed in enumerate(seeds):
        try:
            episode = scored_episode(env, policy, seed)  # (a diverged episode is a failure, as human_loso counts it)
        except ControllerCrashed as crash:
            raise ControllerCrashed(f"episode seed {seed}: {crash}") from None
        rows.append({"unit": unit, "policy": "", "episode": i, "seed": seed, "success": int(episode.success),
                     "outcome": episode.outcome})  # fmt: skip
    env.close()
    return rows


def select_tasks(names: str) -> list[Task]:
    """`all`, or comma-separated task names; BenchmarkError names an unknown one."""
    if names == "all":
        return list(TASKS.values())
    try:
        return [task(n.strip()) for n in names.split(",") if n.strip()]
    except ValueError as exc:
        raise BenchmarkError(str(exc)) from None


@dataclass(frozen=True)
class BenchmarkPlan:
    """What a benchmark request will do: the tasks it scores, those it cannot, and the units still to run."""

    controller: Controller
    tasks: list[Task]
    not_applicable: dict[str, str]
    out: Path
    jobs: list[tuple[Controller, str, str]]
    label: str  # how a leaderboard names the controller
    note: str = ""  # what it is, in a sentence, for the leaderboard


def plan_benchmark(spec: str, names: str, out: Path, label: str = "", note: str = "",
                   checkpoint: str = "final") -> BenchmarkPlan:  # fmt: skip
    """Check a request and list its units not yet scored in `out`; writes nothing. `checkpoint` is the policy file
    of a trained controller: final (policy.pt) or best (best_policy.pt).

    Raises BenchmarkError: an unknown task or controller, a named task the controller cannot take, or an `out`
    that holds another controller's score (or the same one's other checkpoint)."""
    if checkpoint not in ("final", "best"):
        raise BenchmarkError(f"unknown checkpoint {checkpoint!r}; choose final (policy.pt) or best (best_policy.pt)")
    controller = Controller(spec, checkpoint)
    if checkpoint != "final" and controller.kind not in ("run directory", *STUDY_KINDS):
        raise BenchmarkError(f"--checkpoint {checkpoint} picks a trained policy's file; {spec} is a {controller.kind}")
    if controller.kind == "callable":
        controller.callable()  # imports here, so a typo is refused before any episode
    tasks, skipped = [], {}
    for t in select_tasks(names):
        try:
            controller.world(t)
            tasks.append(t)
        except BenchmarkError as exc:
            if names != "all":
                raise
            skipped[t.id] = str(exc)
    if controller.kind == "callable":
        for t in tasks:
            probe(controller, t)
    if controller.kind == "onnx":
        for t in tasks:
            check_input_size(controller, t)
    identity = out / "controller.json"
    if identity.exists():
        held = json.loads(identity.read_text())
        if held["controller"] != spec:
            raise BenchmarkError(f"{out} holds the score of {held['controller']}; use another --out")
        if held.get("checkpoint", "final") != checkpoint:
            raise BenchmarkError(f"{out} holds the score of {spec}'s {held.get('checkpoint', 'final')} policy; use "
                                 f"another --out for its {checkpoint} one")  # fmt: skip
    jobs = [(controller, t.id, u) for t in tasks for u in units(t) if not (out / t.id / f"{u}.csv").exists()]
    return BenchmarkPlan(controller, tasks, skipped, out, jobs, label or Path(spec.rstrip("/")).name, note)


def _read_unit(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def run_benchmark(
    plan: BenchmarkPlan,
    workers: int = 1,
    on_done: Callable[[int, Any], None] | None = None,
    engine: str = "local",
    address: str | None = None,
) -> dict[str, Any]:
    """Score the plan's units (each written as it finishes), on the local process pool or on Ray (`engine`, with
    `address` a cluster to join), then write score_card.json and .md; returns the card."""
    out, spec, kind = plan.out, plan.controller.spec, plan.controller.kind
    out.mkdir(parents=True, exist_ok=True)
    checkpoint = plan.controller.checkpoint
    atomic_write_text(out / "controller.json", json.dumps({"controller": spec, "kind": kind,
                                                           "checkpoint": checkpoint}) + "\n")  # fmt: skip
    write_manifest(out, {"controller": spec, "kind": kind, "checkpoint": checkpoint, "label": plan.label,
                         "tasks": [t.id for t in plan.tasks]})  # fmt: skip

    def save(i: int, rows: list[dict[str, Any]]) -> None:
        _, task_id, unit = plan.jobs[i]
        (out / task_id).mkdir(exist_ok=True)
        atomic_write_csv(out / task_id / f"{unit}.csv", rows, UNIT_FIELDS)
        if on_done is not None:
            on_done(i, rows)

    if engine == "ray":
        from prosthetic_grasp.experiments.studies.ray_engine import map_on_ray

        map_on_ray(score_unit, plan.jobs, workers, address, save)
    else:
        map_in_processes(score_unit, plan.jobs, workers, save)
    cards = []
    for t in plan.tasks:
        rows = [r for u in units(t) for r in _read_unit(out / t.id / f"{u}.csv")]
        cards.append(task_card(t, rows, plan.controller.trained_on(t)))
    card = {"controller": spec, "label": plan.label, "note": plan.note, "kind": kind, "checkpoint": checkpoint,
            "package_version": __version__,
            "tasks": cards, "not_applicable": plan.not_applicable}  # fmt: skip
    atomic_write_text(out / "score_card.json", json.dumps(card, indent=1) + "\n")
    atomic_write_text(out / "score_card.md", card_markdown(card))
    return card
