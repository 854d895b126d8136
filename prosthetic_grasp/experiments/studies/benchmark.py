"""Score any controller on the registered tasks (`prosthetic-grasp benchmark`): a score card in JSON and Markdown.

A controller is a run directory of `train` or `distill`, a `human-loso` experiment folder (each subject scored by
the policies of the folds that held it out: the reach tasks' leave-one-subject-out protocol), an ONNX file of
`export`, a Python callable given as
`module:function` (observation in, action out: a lab's own controller, no training code of ours), or a built-in
expert's name. Each task (prosthetic_grasp/tasks.py) is cut into units (a subject of a reach task, an item, or 25
seeds of a world), each unit's episodes are written to `OUT/<task id>/<unit>.csv` as it finishes, and a unit
already there is kept: a stopped benchmark resumes. Units run in parallel on the process pool.
"""

from __future__ import annotations

import csv
import importlib
import json
import os
import sys
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from prosthetic_grasp import __version__
from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError, ProstheticGraspEnv
from prosthetic_grasp.env.options import POLICY_INPUT, EnvOptions
from prosthetic_grasp.experiments.atomic_files import atomic_write_csv, atomic_write_text
from prosthetic_grasp.experiments.rollout import Policy, run_episode
from prosthetic_grasp.experiments.studies.human_loso import FOLD_PREFIX, held_out_episodes
from prosthetic_grasp.experiments.studies.process_pool import map_in_processes
from prosthetic_grasp.experiments.studies.robustness import Cell, cell_env, grid_cells
from prosthetic_grasp.experiments.studies.score_card import card_markdown, task_card
from prosthetic_grasp.experiments.studies.solvability import GRASP_POINT_SEED
from prosthetic_grasp.experiments.training.manifest import write_manifest
from prosthetic_grasp.expert.scripted_expert import EXPERT_PRESETS, make_expert
from prosthetic_grasp.tasks import REACH_SEED, TASKS, Task, task

if TYPE_CHECKING:
    from prosthetic_grasp.runtime import GraspController

assert REACH_SEED == GRASP_POINT_SEED, "a reach task's episodes are the oracle's"
UNIT_FIELDS = ("unit", "policy", "episode", "seed", "success", "outcome")
"""A unit's rows: `policy` names the fold's trial for a human-loso study (empty otherwise)."""
SEEDS_A_UNIT = 25
EXPERTS: tuple[str, ...] = (*EXPERT_PRESETS, "object")


class BenchmarkError(ValueError):
    """A controller or task that cannot be scored, in one line naming it and what to do."""


class ControllerCrashed(RuntimeError):
    """A lab's callable raised, or gave an action the environment refused, during an episode: the message names
    the task, the unit and the episode's seed, then the controller's own traceback."""


@dataclass(frozen=True)
class Controller:
    """What `benchmark` scores, named by the command line's POLICY (picklable: it travels to the workers)."""

    spec: str

    @cached_property
    def kind(self) -> str:
        if (Path(self.spec) / "sweep.json").is_file():
            if json.loads((Path(self.spec) / "sweep.json").read_text()).get("experiment") != "human-loso":
                raise BenchmarkError(f"{self.spec} is an experiment folder; the benchmark scores human-loso's folds, "
                                     "or a run directory in it (trials/NAME)")  # fmt: skip
            return "human-loso study"
        if Path(self.spec).is_dir():
            return "run directory"
        if self.spec.endswith(".onnx"):
            return "onnx"
        if self.spec in EXPERTS:
            return "expert"
        if ":" in self.spec:
            return "callable"
        raise BenchmarkError(f"POLICY {self.spec!r} is neither a run directory, an .onnx file, module:function nor "
                             f"an expert ({', '.join(EXPERTS)})")  # fmt: skip

    def fold_policies(self, subject: str) -> list[tuple[str, Path]]:
        """A human-loso study's trained policies that held `subject` out: (trial name, run directory)."""
        trials = sorted((Path(self.spec) / "trials").glob(f"{FOLD_PREFIX}{subject}-seed*"))
        return [(t.name, t) for t in trials if (t / "policy.pt").is_file()]

    @cached_property
    def inputs(self) -> dict[str, Any]:
        """The observation options the controller reads (empty: it takes the task's); read from its files once."""
        if self.kind in ("run directory", "human-loso study"):
            from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

            run = self.spec
            if self.kind == "human-loso study":
                found = sorted(Path(self.spec).glob(f"trials/{FOLD_PREFIX}*/policy.pt"))
                if not found:
                    raise BenchmarkError(f"{self.spec}: no trial of this study holds its policy.pt (a folder of "
                                         "small files only?); score the folder the study trained in")  # fmt: skip
                run = str(found[0].parent)
            options = load_run_policy(run).env_options
            return {k: getattr(options, k) for k in (*POLICY_INPUT, "action_mode", "hand")}
        if self.kind == "onnx":
            meta = exported_controller(self.spec).metadata
            if meta.get("kind") == "student":
                return {"obs_set": "O6"} | ({"hand": meta["hand"]} if "hand" in meta else {})
            keep = ("obs_set", "obs_extra", "action_mode", "obs_history", "obs_history_step", "hand")
            return {"obs_extra": ""} | {k: meta[k] for k in keep if k in meta}  # (files before 2026-12-24: no extras)
        return {}

    def trained_on(self, t: Task) -> set[str] | None:
        """The task's units this controller trained on: a run directory's subjects or items (from its config);
        none for an expert or a lab's callable; None (unknown) for an ONNX file."""
        if self.kind == "onnx":
            return None
        if self.kind != "run directory" or not t.split:  # a study: each subject scored by the folds that held it out
            return set()
        from prosthetic_grasp.env.objects import parse_objects
        from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

        options = load_run_policy(self.spec).env_options
        if t.split == "subjects":
            return {r.subject for r in options.human_reaches()} if options.transport == "human" else set()
        return set(parse_objects(options.objects)) if options.objects else set()

    def world(self, t: Task) -> EnvOptions:
        """The task's world with the controller's observation; BenchmarkError when it cannot take the task."""
        world, wants = t.env_options(), dict(self.inputs)
        if self.kind == "human-loso study" and t.split != "subjects":
            raise BenchmarkError(f"{t.id} is not split by subject: a human-loso study scores on the reach tasks")
        if wants.get("hand", world.hand) != world.hand:
            raise BenchmarkError(f"{t.id} fixes hand={world.hand}; {self.spec} was trained with hand={wants['hand']}")
        camera = (wants.get("obs_set", world.obs_set) == "O6", world.obs_set == "O6")
        if camera[0] != camera[1]:  # (an expert reads the world, not the observation: it takes every task)
            raise BenchmarkError(f"{t.id} is {'a palm-camera' if camera[1] else 'a state'} task and {self.spec} "
                                 f"reads {'O6' if camera[0] else wants.get('obs_set')}: score it on the "
                                 f"{'camera' if camera[0] else 'state'} tasks")  # fmt: skip
        wants.pop("hand", None)
        return world.replace(**wants) if wants else world

    def policy(self, world: EnvOptions) -> Policy:
        """The controller as a Policy for an environment of `world` (built in the worker that runs it)."""
        from prosthetic_grasp.env.hands import load_hand

        if self.kind == "expert":
            return make_expert(self.spec, world.n_actions(), load_hand(world.hand))
        if self.kind == "run directory":
            from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

            return load_run_policy(self.spec)
        if self.kind == "onnx":
            return _OnnxPolicy(self.spec)
        return _CallablePolicy(self.callable(), self.spec, world.n_actions())

    def callable(self) -> Callable[[Any], Any]:
        """module:function, imported as `python -m` would (the working directory first on the path)."""
        module, _, name = self.spec.partition(":")
        if os.getcwd() not in sys.path:
            sys.path.insert(0, os.getcwd())
        try:
            fn = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError) as exc:
            raise BenchmarkError(f"POLICY {self.spec}: cannot import {name} from {module} ({exc})") from None
        if not callable(fn):
            raise BenchmarkError(f"POLICY {self.spec}: {name} is not callable")
        return fn


class _CallablePolicy:
    """A lab's `module:function` as a Policy: an exception in it, or an action of the wrong size or not finite,
    becomes ControllerCrashed with the controller's own traceback and the recording where there is one."""

    def __init__(self, fn: Callable[[Any], Any], spec: str, n_act: int) -> None:
        self.fn, self.spec, self.n_act = fn, spec, n_act

    def __call__(self, obs: Any, info: Mapping[str, Any]) -> np.ndarray:
        where = f"reach {info['reach']}: " if "reach" in info else ""
        try:
            action = np.asarray(self.fn(obs), dtype=np.float32)
        except Exception:  # noqa: BLE001 - the lab's code: its traceback is the report
            raise ControllerCrashed(f"{where}the controller raised:\n{traceback.format_exc()}") from None
        if action.shape != (self.n_act,) or not np.all(np.isfinite(action)):
            raise ControllerCrashed(f"{where}the controller returned {action.tolist()!r}; the task takes "
                                    f"{self.n_act} finite value(s) in [-1, 1]")  # fmt: skip
        return action


def exported_controller(path: str) -> GraspController:
    """An exported file on the torch-free runtime: the NumPy backend for a state policy (no ONNX Runtime needed),
    ONNX Runtime for a palm-camera student (the backend that runs its convolutions)."""
    from prosthetic_grasp.runtime import METADATA_KEY, GraspController

    try:
        import onnx
    except ImportError:  # (the NumPy backend reads the file with onnx: without it, ONNX Runtime runs both kinds)
        return GraspController(path)
    props = onnx.load(path, load_external_data=False).metadata_props
    kind = json.loads(next((p.value for p in props if p.key == METADATA_KEY), "{}")).get("kind")
    return GraspController(path, backend="onnxruntime" if kind == "student" else "numpy")


class _OnnxPolicy:
    """An exported controller as a Policy: reset at each episode's first step (info["world"] is there)."""

    def __init__(self, path: str) -> None:
        self.controller = exported_controller(path)

    def __call__(self, obs: Any, info: Mapping[str, Any]) -> np.ndarray:
        if "world" in info:
            self.controller.reset()
        if isinstance(obs, dict):
            return self.controller(obs["sensed"], image=obs["image"])
        return self.controller(obs)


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
    if controller.kind == "human-loso study":
        from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

        policies: list[tuple[str, Policy]] = [(n, load_run_policy(run)) for n, run in controller.fold_policies(unit)]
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
            episode = run_episode(env, policy, seed)
            success, outcome = episode.success, episode.outcome
        except PhysicsDivergenceError:  # a failure, counted as human_loso counts it
            success, outcome = False, "knocked over"
        except ControllerCrashed as crash:
            raise ControllerCrashed(f"episode seed {seed}: {crash}") from None
        rows.append({"unit": unit, "policy": "", "episode": i, "seed": seed, "success": int(success),
                     "outcome": outcome})  # fmt: skip
    env.close()
    return rows


def check_input_size(controller: Controller, t: Task) -> None:
    """BenchmarkError when an exported controller reads another number of values than the task's observation."""
    world = controller.world(t)
    if world.obs_set == "O6":
        return
    want = exported_controller(controller.spec).n_obs
    env = ProstheticGraspEnv(world)
    got = int(np.prod(env.observation_space.shape or (0,)))
    env.close()
    if got != want:
        raise BenchmarkError(f"{controller.spec} reads {want} values and {t.id} gives {got} ({world.obs_set}, "
                             f"obs_extra={world.obs_extra!r}): export the run again with this version, whose "
                             "files name their observation extras")  # fmt: skip


def probe(controller: Controller, t: Task) -> None:
    """A lab's callable called once on the task's first observation: BenchmarkError, before any episode, when it
    raises or its action has the wrong size or is not finite."""
    world = controller.world(t)
    env = ProstheticGraspEnv(world)
    obs, _ = env.reset(seed=t.seed)
    shape = env.action_space.shape
    env.close()
    try:
        action = np.asarray(controller.callable()(obs), dtype=np.float64)
    except Exception as exc:  # noqa: BLE001 - the user's code
        raise BenchmarkError(f"POLICY {controller.spec} raised {type(exc).__name__} on {t.id}'s first "
                             f"observation: {exc}") from None  # fmt: skip
    if action.shape != shape or not np.all(np.isfinite(action)):
        raise BenchmarkError(f"POLICY {controller.spec} returned {action.tolist()!r} (shape {action.shape}) on "
                             f"{t.id}'s first observation; the task takes {shape[0]} finite value(s) in [-1, 1]")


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


def plan_benchmark(spec: str, names: str, out: Path, label: str = "", note: str = "") -> BenchmarkPlan:
    """Check a request and list its units not yet scored in `out`; writes nothing.

    Raises BenchmarkError: an unknown task or controller, a named task the controller cannot take, or an `out`
    that holds another controller's score."""
    controller = Controller(spec)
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
    if identity.exists() and json.loads(identity.read_text())["controller"] != spec:
        raise BenchmarkError(f"{out} holds the score of {json.loads(identity.read_text())['controller']}; "
                             "use another --out")  # fmt: skip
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
    atomic_write_text(out / "controller.json", json.dumps({"controller": spec, "kind": kind}) + "\n")
    write_manifest(out, {"controller": spec, "kind": kind, "label": plan.label, "tasks": [t.id for t in plan.tasks]})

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
    card = {"controller": spec, "label": plan.label, "note": plan.note, "kind": kind, "package_version": __version__,
            "tasks": cards, "not_applicable": plan.not_applicable}  # fmt: skip
    atomic_write_text(out / "score_card.json", json.dumps(card, indent=1) + "\n")
    atomic_write_text(out / "score_card.md", card_markdown(card))
    return card
