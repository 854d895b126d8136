"""Distill a state policy (the teacher) into a palm-camera student on O6 by DAgger (Ross et al. 2011).

Iteration 0: the teacher acts and each step is recorded as (image, sensed, the teacher's command). Every
later iteration the student acts, the teacher labels the states the student reaches, and the student is
trained again on everything gathered so far (mean squared error on the command, random-shift augmentation
of the images, as DrQ). The teacher reads the noiseless state of the student's own world
(`ProstheticGraspEnv.state_observation`, with its `obs_extra` elements: touch is the student's own sensors'
reading); the student never sees the state.

A distillation is a run directory: `config.json`, `policy.pt` (the latest student) and `best_policy.pt` (by
test success), `metrics.csv` and `learning_curve.png`, and `checkpoints/` (the student, its optimizer and
generators after each iteration, with the gathered data as one segment per iteration), so a killed
distillation continues from its last finished iteration and ends where an uninterrupted one would.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from tqdm import tqdm

from prosthetic_grasp.agent.student import MIN_IMAGE_SIZE, StudentPolicy, random_shift
from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError, ProstheticGraspEnv
from prosthetic_grasp.env.options import POLICY_INPUT, EnvOptions
from prosthetic_grasp.experiments.atomic_files import atomic_write_bytes, atomic_write_csv, atomic_write_text
from prosthetic_grasp.experiments.rollout import scored_episode
from prosthetic_grasp.experiments.training.checkpoint import (
    load_latest_valid,
    package_versions,
    prune_checkpoints,
    save_checkpoint,
    write_segment,
)
from prosthetic_grasp.experiments.training.distill_config import DistillConfig
from prosthetic_grasp.experiments.training.run_dir import lock_run_dir
from prosthetic_grasp.experiments.training.trained_policy import RunPolicy, TrainedPolicy

COLLECT_SEED_OFFSET = 30_000_000  # distillation episodes: seed + this + 1000 * iteration + episode
TEST_SEED_OFFSET = 40_000_000  # the same test episodes after every iteration, none of them gathered
KIND = "student"
"""`kind` of a distilled policy file."""
METRIC_FIELDS = ("iteration", "frames", "loss", "test_success", "test_return", "teacher_test_success", "wall_time_s")


def student_options(teacher: RunPolicy, given: Mapping[str, Any]) -> EnvOptions:
    """The student's world: the teacher's, with O6 and the options a user `given` on top; ValueError when the
    teacher cannot teach in it (not a state policy, or another action mode)."""
    if teacher.env_options.obs_set == "O6" or not isinstance(teacher, TrainedPolicy):
        raise ValueError("the teacher must be a state policy (O0-O5); this run is itself a camera student")
    if teacher.env_options.object_size_error:
        raise ValueError(f"the teacher sees the object's size with an error (object_size_error="
                         f"{teacher.env_options.object_size_error:g}), which distillation does not reproduce: "
                         "distill a teacher trained without it")  # fmt: skip
    if teacher.env_options.obs_history > 1:
        raise ValueError(f"the teacher sees obs_history={teacher.env_options.obs_history} frames and distillation "
                         "shows it the present one: distill a teacher trained with obs_history 1")
    given = {**given, "obs_set": given.get("obs_set", "O6")}  # the student's input, then the teacher's world
    world = teacher.env_options.for_run(**{k: v for k, v in given.items() if k not in POLICY_INPUT})
    # (the teacher's obs_extra it reads itself, state_observation; the student's touch is in O6's "sensed")
    options = world.replace(**{"obs_extra": "", **{k: v for k, v in given.items() if k in POLICY_INPUT}})
    if options.obs_set != "O6":
        raise ValueError(f"the student observes O6; got --obs-set {options.obs_set}")
    if options.image_size < MIN_IMAGE_SIZE:
        raise ValueError(f"--image-size {options.image_size}: the student needs images of at least {MIN_IMAGE_SIZE} px")
    if options.action_mode != teacher.env_options.action_mode:
        raise ValueError(f"the teacher commands action_mode={teacher.env_options.action_mode}; a student with "
                         f"--action-mode {options.action_mode} cannot learn from it")  # fmt: skip
    return options


class Distiller:
    """DAgger from `teacher` into a `StudentPolicy`, into `run_dir`."""

    def __init__(self, teacher: TrainedPolicy, teacher_file: Path, options: EnvOptions, config: DistillConfig,
                 run_dir: Path) -> None:  # fmt: skip
        config.check()
        self.teacher, self.options, self.config, self.run_dir = teacher, options, config, Path(run_dir)
        self.record = {"kind": "distill", "teacher": str(teacher_file),
                       "teacher_obs_set": teacher.env_options.obs_set, "distill": dataclasses.asdict(config),
                       "env": options.as_dict(), "seed": config.seed}  # fmt: skip
        torch.set_num_threads(config.torch_threads)
        torch.manual_seed(config.seed)
        self.env = ProstheticGraspEnv(options)
        space = self.env.observation_space
        assert isinstance(space, spaces.Dict)  # O6, checked by student_options
        height, width, channels = space["image"].shape or ()
        n_sensed = (space["sensed"].shape or (0,))[0]
        self.student = StudentPolicy((height, width, channels), n_sensed, self.env.action_space.shape[0])
        self.optimizer = torch.optim.Adam(self.student.parameters(), lr=config.lr)
        self.generator = torch.Generator().manual_seed(config.seed)
        self.iteration = 0
        self.data: dict[str, list[np.ndarray]] = {"image": [], "sensed": [], "action": []}
        self.segments: list[dict[str, Any]] = []
        self.metrics: list[dict[str, Any]] = []
        self.best = (-1.0, -float("inf"))
        self.wall_time = 0.0
        self.teacher_test_success: float | None = None

    # ------------------------------------------------------------------------------------------
    def act(self, obs: dict[str, np.ndarray], info: Mapping[str, Any] | None = None) -> np.ndarray:
        """The student's command for one O6 observation."""
        return self.student.act(obs)

    def label(self, info: Mapping[str, Any]) -> np.ndarray:
        """The teacher's command for the environment's state now (`info`: the step's, for a residual teacher)."""
        teacher = self.teacher.env_options
        return self.teacher(self.env.state_observation(teacher.obs_set, teacher.extra_elements()), info)

    def gather(self, iteration: int) -> dict[str, np.ndarray]:
        """One iteration's episodes: the teacher acts in iteration 0, the student after; the teacher labels all."""
        torch.set_num_threads(1)  # one observation at a time: a second thread only waits
        images, sensed, actions = [], [], []
        for j in range(self.config.episodes):
            obs, info = self.env.reset(seed=self.config.seed + COLLECT_SEED_OFFSET + 1000 * iteration + j)
            done = False
            while not done:
                target = self.label(info)
                images.append(obs["image"])
                sensed.append(obs["sensed"])
                actions.append(target)
                action = target if iteration == 0 else self.act(obs)
                try:
                    obs, _, terminated, truncated, info = self.env.step(action)
                except PhysicsDivergenceError:  # the states before it are sound; the episode cannot go on
                    break
                done = terminated or truncated
            self._bar.update(1)
        return {"image": np.stack(images), "sensed": np.stack(sensed).astype(np.float32),
                "action": np.stack(actions).astype(np.float32)}  # fmt: skip

    def train(self) -> float:
        """`gradient_steps` updates on all data so far; the mean loss of the last 50."""
        c = self.config
        torch.set_num_threads(c.torch_threads)
        images = torch.as_tensor(np.concatenate(self.data["image"]))
        sensed = torch.as_tensor(np.concatenate(self.data["sensed"]))
        actions = torch.as_tensor(np.concatenate(self.data["action"]))
        if self.iteration == 0:  # the sensed vector's scale, from the teacher's own episodes, then held
            self.student.set_normalization(sensed.mean(0), sensed.std(0))
        losses = []
        self.student.train()
        for _ in range(c.gradient_steps):
            idx = torch.randint(len(actions), (c.batch_size,), generator=self.generator)
            batch = images[idx]
            if c.augment:
                batch = random_shift(batch, self.generator)
            loss = torch.nn.functional.mse_loss(self.student(batch, sensed[idx]), actions[idx])
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.optimizer.step()
            losses.append(loss.item())
        self.student.eval()
        return float(np.mean(losses[-50:]))

    def test(self, policy: Any) -> tuple[float, float]:
        """Success rate and mean return of `policy` on the fixed test episodes."""
        torch.set_num_threads(1)
        seed = self.config.seed + TEST_SEED_OFFSET
        results = []
        for i in range(self.config.test_episodes):
            episode = scored_episode(self.env, policy, seed + i)  # (diverged: a failure, as in the studies)
            results.append((episode.success, episode.episode_return))
        if not results:
            return float("nan"), float("nan")
        return float(np.mean([s for s, _ in results])), float(np.mean([r for _, r in results]))

    def teacher_on_state(self, obs: Any, info: Mapping[str, Any]) -> np.ndarray:
        return self.label(info)

    # ------------------------------------------------------------------------------------------
    def run(self, progress: bool = True) -> dict[str, Any]:
        """Distill until `iterations` are done (continuing a resumed run); returns the last metrics row."""
        c = self.config
        self.run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.run_dir / "config.json", json.dumps(self.record, indent=1))
        self._bar = tqdm(total=c.iterations * c.episodes, initial=self.iteration * c.episodes, unit="episode",
                         desc=self.run_dir.name, disable=not progress, dynamic_ncols=True)  # fmt: skip
        try:
            if self.teacher_test_success is None:
                self.teacher_test_success = self.test(self.teacher_on_state)[0]
            started = time.perf_counter() - self.wall_time
            while self.iteration < c.iterations:
                batch = self.gather(self.iteration)
                start = sum(len(a) for a in self.data["action"])
                self.segments.append(write_segment(self.run_dir, "dagger", start, batch, compress=True))
                for key in self.data:
                    self.data[key].append(batch[key])
                self._bar.set_description_str(f"{self.run_dir.name} (updating, then testing)")
                loss = self.train()
                success, ret = self.test(self.act)
                self._bar.set_description_str(self.run_dir.name)
                self.iteration += 1
                self.wall_time = time.perf_counter() - started
                row = {"iteration": self.iteration, "frames": start + len(batch["action"]), "loss": loss,
                       "test_success": success,
                       "test_return": ret, "teacher_test_success": self.teacher_test_success,
                       "wall_time_s": round(self.wall_time, 2)}  # fmt: skip
                self.metrics.append(row)
                self._bar.set_postfix(loss=f"{loss:.4f}", success=f"{success:.0%}",
                                      teacher=f"{self.teacher_test_success:.0%}")  # fmt: skip
                self._records(row)
                save_checkpoint(self.run_dir, self.state_dict(), int(row["frames"]), keep=1)
            self.save_policy(self.run_dir / "policy.pt")
        finally:
            self._bar.close()
        return self.metrics[-1]

    def _records(self, row: dict[str, Any]) -> None:
        from prosthetic_grasp.experiments.plots import distill_curve_png

        atomic_write_csv(self.run_dir / "metrics.csv", self.metrics, METRIC_FIELDS)
        if (row["test_success"], row["test_return"]) > self.best:
            self.best = (row["test_success"], row["test_return"])
            self.save_policy(self.run_dir / "best_policy.pt")
        distill_curve_png(self.metrics, self.run_dir / "learning_curve.png", title=f"{self.run_dir.name}: DAgger")

    def payload(self) -> dict[str, Any]:
        """What a student's policy file holds."""
        s = self.student
        arch = {"image_shape": list(s.image_shape), "n_sensed": s.n_sensed,
                "n_act": self.env.action_space.shape[0]}  # fmt: skip
        frames = self.metrics[-1]["frames"] if self.metrics else 0
        return {"kind": KIND, "student": s.state_dict(), "arch": arch, "config": self.record,
                "iteration": self.iteration, "frames": frames, "versions": package_versions()}  # fmt: skip

    def save_policy(self, path: Path) -> None:
        buf = io.BytesIO()
        torch.save(self.payload(), buf)
        atomic_write_bytes(path, buf.getvalue())

    def state_dict(self) -> dict[str, Any]:
        return {"record": self.record, "student": self.student.state_dict(), "optimizer": self.optimizer.state_dict(),
                "generator": self.generator.get_state(), "iteration": self.iteration, "metrics": self.metrics,
                "best": self.best, "wall_time": self.wall_time, "teacher_test_success": self.teacher_test_success,
                "segments": {"dagger": self.segments}}  # fmt: skip

    def resume(self) -> bool:
        """Continue from the newest valid checkpoint (False: none). ValueError when it was made with other settings."""
        found = load_latest_valid(self.run_dir)
        if found is None:
            return False
        state = found[0]
        if state["record"] != self.record:
            raise ValueError(f"{self.run_dir} holds a distillation with other settings (teacher, options or "
                             "config); choose another --out")  # fmt: skip
        self.student.load_state_dict(state["student"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.generator.set_state(state["generator"])
        self.iteration, self.metrics, self.best = state["iteration"], state["metrics"], tuple(state["best"])
        self.wall_time, self.teacher_test_success = state["wall_time"], state["teacher_test_success"]
        self.segments = state["segments"]["dagger"]
        self.data = {key: [arrays[key] for _, arrays in state["segment_data"]["dagger"]] for key in self.data}
        return True


def distill(teacher: TrainedPolicy, teacher_file: Path, options: EnvOptions, config: DistillConfig, run_dir: Path,
            progress: bool = True) -> tuple[Distiller, bool]:  # fmt: skip
    """Distill (or continue distilling) `teacher`, loaded from `teacher_file`, into `run_dir`; returns the
    distiller and whether it resumed."""
    distiller = Distiller(teacher, teacher_file, options, config, run_dir)
    lock = lock_run_dir(Path(run_dir), f"pid {os.getpid()} (distill)")  # RunInUseError while another holds it
    try:
        resumed = distiller.resume()
        distiller.run(progress)
        prune_checkpoints(run_dir, 1)
    finally:
        lock.close()
    return distiller, resumed
