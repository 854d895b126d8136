"""What `prosthetic-grasp benchmark` scores: a controller named by POLICY (a run directory, a human-loso study, a
folder of runs, an exported ONNX file, a lab's `module:function` or a built-in expert), the world it takes on each
task, and the checks made on it before any episode (studies/benchmark.py plans and runs the units)."""

from __future__ import annotations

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

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.options import POLICY_INPUT, EnvOptions
from prosthetic_grasp.experiments.rollout import Policy
from prosthetic_grasp.experiments.studies.human_loso import FOLD_PREFIX
from prosthetic_grasp.experiments.training.run_dir import POLICY_FILES, run_policy_file
from prosthetic_grasp.expert.scripted_expert import EXPERT_PRESETS, MEMBERS, make_expert
from prosthetic_grasp.tasks import Task

if TYPE_CHECKING:
    from prosthetic_grasp.runtime import GraspController

EXPERTS: tuple[str, ...] = (*EXPERT_PRESETS, "object", *MEMBERS)
STUDY_KINDS: tuple[str, ...] = ("human-loso study", "folder of runs")
"""Controllers of several policies: each subject of a reach task is scored by those that held it out."""


class BenchmarkError(ValueError):
    """A controller or task that cannot be scored, in one line naming it and what to do."""


class ControllerCrashed(RuntimeError):
    """A lab's callable raised, or gave an action the environment refused, during an episode: the message names
    the task, the unit and the episode's seed, then the controller's own traceback."""


@dataclass(frozen=True)
class Controller:
    """What `benchmark` scores, named by the command line's POLICY (picklable: it travels to the workers)."""

    spec: str
    checkpoint: str = "final"  # a trained policy's file: final (policy.pt) or best (best_policy.pt, the kept one)

    @cached_property
    def kind(self) -> str:
        if (Path(self.spec) / "sweep.json").is_file():
            if json.loads((Path(self.spec) / "sweep.json").read_text()).get("experiment") != "human-loso":
                raise BenchmarkError(f"{self.spec} is an experiment folder; the benchmark scores human-loso's folds, "
                                     "or a run directory in it (trials/NAME)")  # fmt: skip
            return "human-loso study"
        if Path(self.spec).is_dir():
            if not (Path(self.spec) / "config.json").is_file() and self.runs:
                return "folder of runs"
            return "run directory"
        if self.spec.endswith(".onnx"):
            return "onnx"
        if self.spec in EXPERTS:
            return "expert"
        if ":" in self.spec:
            return "callable"
        experts = ", ".join((*EXPERT_PRESETS, "object", f"{MEMBERS[0]}-{len(MEMBERS) - 1}"))
        raise BenchmarkError(f"POLICY {self.spec!r} is neither a run directory, an .onnx file, module:function nor "
                             f"an expert ({experts})")  # fmt: skip

    @cached_property
    def runs(self) -> list[Path]:
        """A folder of runs' run directories (its subfolders, or links to them, holding config.json and
        policy.pt), sorted by name."""
        return sorted(d for d in Path(self.spec).iterdir() if (d / "config.json").is_file() and
                      run_policy_file(d, self.checkpoint).is_file())  # fmt: skip

    @cached_property
    def run_subjects(self) -> dict[str, set[str]]:
        """A folder of runs: the recorded subjects each run trained on, by its name (none for the minimum-jerk
        transport)."""
        return {run.name: _trained_subjects(EnvOptions.from_dict(json.loads((run / "config.json").read_text())["env"]))
                for run in self.runs}  # fmt: skip

    def fold_policies(self, subject: str) -> list[tuple[str, Path]]:
        """The policies that held `subject` out: (name, run directory), a human-loso study's trials of that fold
        or a folder of runs' runs that did not train on it."""
        if self.kind == "folder of runs":
            return [(run.name, run) for run in self.runs if subject not in self.run_subjects[run.name]]
        trials = sorted((Path(self.spec) / "trials").glob(f"{FOLD_PREFIX}{subject}-seed*"))
        return [(t.name, t) for t in trials if run_policy_file(t, self.checkpoint).is_file()]

    @cached_property
    def inputs(self) -> dict[str, Any]:
        """The observation options the controller reads (empty: it takes the task's); read from its files once."""
        if self.kind in ("run directory", *STUDY_KINDS):
            from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

            if self.kind == "folder of runs":
                return self._shared_inputs()
            run = self.spec
            if self.kind == "human-loso study":
                name = POLICY_FILES[self.checkpoint]
                found = sorted(Path(self.spec).glob(f"trials/{FOLD_PREFIX}*/{name}"))
                if not found:
                    raise BenchmarkError(f"{self.spec}: no trial of this study holds its {name} (a folder of "
                                         "small files only?); score the folder the study trained in")  # fmt: skip
                run = str(found[0].parent)
            return _policy_inputs(load_run_policy(run, self.checkpoint).env_options)
        if self.kind == "onnx":
            meta = self.exported[0]
            if meta.get("kind") == "student":
                return {"obs_set": "O6"} | ({"hand": meta["hand"]} if "hand" in meta else {})
            keep = ("obs_set", "obs_extra", "action_mode", "obs_history", "obs_history_step", "hand")
            return {"obs_extra": ""} | {k: meta[k] for k in keep if k in meta}  # (files before 2026-12-24: no extras)
        return {}

    def _shared_inputs(self) -> dict[str, Any]:
        """A folder of runs' observation options, the same for every run (BenchmarkError names one that differs)."""
        from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

        seen: dict[str, Any] = {}
        for run in self.runs:
            inputs = _policy_inputs(load_run_policy(run, self.checkpoint).env_options)
            if seen and inputs != seen:
                differs = next(k for k in inputs if inputs[k] != seen[k])
                raise BenchmarkError(f"{run} reads {differs}={inputs[differs]!r}, {self.runs[0].name} "
                                     f"{seen[differs]!r}: a folder of runs scores runs of one observation")  # fmt: skip
            seen = inputs
        return seen

    @cached_property
    def exported(self) -> tuple[dict[str, Any], int]:
        """An ONNX file's metadata and the number of values it reads, from the file once (kept as plain values,
        so the controller stays picklable)."""
        controller = exported_controller(self.spec)
        return controller.metadata, controller.n_obs

    def trained_on(self, t: Task) -> set[str] | None:
        """The task's units this controller trained on: a run directory's subjects or items (from its config);
        none for an expert or a lab's callable; None (unknown) for an ONNX file."""
        if self.kind == "onnx":
            return None
        if self.kind != "run directory" or not t.split:  # a study: each subject scored by the folds that held it out
            return set()
        from prosthetic_grasp.env.objects import parse_objects
        from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

        options = load_run_policy(self.spec, self.checkpoint).env_options
        if t.split == "subjects":
            return _trained_subjects(options)
        return set(parse_objects(options.objects)) if options.objects else set()

    def world(self, t: Task) -> EnvOptions:
        """The task's world with the controller's observation; BenchmarkError when it cannot take the task."""
        world, wants = t.env_options(), dict(self.inputs)
        if self.kind in STUDY_KINDS and t.split != "subjects":
            raise BenchmarkError(f"{t.id} is not split by subject: a {self.kind} scores on the reach tasks")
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

            return load_run_policy(self.spec, self.checkpoint)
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


def _policy_inputs(options: EnvOptions) -> dict[str, Any]:
    """What a trained policy reads of the world: its observation options, action mode and hand."""
    return {k: getattr(options, k) for k in (*POLICY_INPUT, "action_mode", "hand")}


def _trained_subjects(options: EnvOptions) -> set[str]:
    """The recorded subjects a run of `options` trained on (none on the minimum-jerk transport)."""
    return {r.subject for r in options.human_reaches()} if options.transport == "human" else set()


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


def check_input_size(controller: Controller, t: Task) -> None:
    """BenchmarkError when an exported controller reads another number of values than the task's observation."""
    world = controller.world(t)
    if world.obs_set == "O6":
        return
    want = controller.exported[1]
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
