"""The training loop of Algorithm 1: SAC with a rollout buffer D and an expert buffer D' mixed at ratio beta.

This is the one place that wires the environment, the scripted expert and the learner together.
"""

from __future__ import annotations

import io
import json
import math
import os
import pickle
import random
import sys
import time
from collections import deque
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np
import torch
from gymnasium import spaces
from tqdm import tqdm

from prosthetic_grasp.agent.normalization import ObservationNormalizer
from prosthetic_grasp.agent.replay_buffer import ReplayBuffer, sample_mixed
from prosthetic_grasp.agent.sac import INITIAL_ALPHA, SAC, SACSettings
from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError, ProstheticGraspEnv
from prosthetic_grasp.experiments.atomic_files import (
    atomic_write_bytes,
    atomic_write_csv,
    atomic_write_text,
    remove_unfinished_writes,
)
from prosthetic_grasp.experiments.rollout import run_episode
from prosthetic_grasp.experiments.training.checkpoint import (
    load_latest_valid,
    package_versions,
    prune_checkpoints,
    save_checkpoint,
    write_segment,
)
from prosthetic_grasp.experiments.training.collection import (
    ACTOR_SEED_OFFSET,
    ActorProcess,
    ActorStart,
    Collector,
    Stream,
    draw_expert_lead,
)
from prosthetic_grasp.experiments.training.compat import read_streams
from prosthetic_grasp.experiments.training.config import TrainConfig
from prosthetic_grasp.experiments.training.run_dir import RunDirError, default_run_dir, lock_run_dir, read_run_config
from prosthetic_grasp.experiments.training.trained_policy import policy_payload
from prosthetic_grasp.expert.scripted_expert import make_expert, with_correction

BUFFERS: tuple[str, ...] = ("rollout_buffer", "expert_buffer")
"""The trainer's replay buffers, D and D' (checkpointed as segments under these names)."""
EXPERT_SEED_OFFSET = 1_000_003  # the expert's environment draws its own reaches
STARTS_SEED_OFFSET = 3_000_017  # the draws of expert-state starts
TEST_SEED_OFFSET = 2_000_003  # test episodes use fresh reaches no training episode sees

METRIC_FIELDS = (
    "epoch", "frames", "agent_episodes", "expert_episodes", "updates", "test_return", "test_success",
    "train_return", "train_success", "loss_v", "loss_q", "loss_pi", "alpha", "wall_time_s",
)  # fmt: skip


def make_env(config: TrainConfig, **kwargs: Any) -> ProstheticGraspEnv:
    """The environment a run trains and tests on."""
    return ProstheticGraspEnv(config.env, **kwargs)


def sac_settings(config: TrainConfig) -> SACSettings:
    """The update's hyperparameters from a run config."""
    return SACSettings(
        lr=config.lr, gamma=config.gamma, tau=config.tau, reward_scale=config.reward_scale, hidden=config.hidden,
        layers=config.layers, twin_q=config.twin_q, learn_alpha=config.learn_alpha,
        target_entropy=config.target_entropy * config.env.n_actions(),
        critic_layer_norm=config.critic_layer_norm, bf16=config.bf16, bc_weight=config.bc_weight,
        initial_alpha=INITIAL_ALPHA,
    )  # fmt: skip


class Trainer:
    """Runs Algorithm 1 for a config into a run directory, with checkpoints it can resume from."""

    def __init__(self, config: TrainConfig, run_dir: Path) -> None:
        self.config = c = config
        self.run_dir = Path(run_dir)
        torch.set_num_threads(c.torch_threads)
        random.seed(c.seed)
        np.random.seed(c.seed % 2**32)
        torch.manual_seed(c.seed)
        self.rng = np.random.default_rng(c.seed)
        self.starts_rng = np.random.default_rng(c.seed + STARTS_SEED_OFFSET)

        agent_env = make_env(c)
        expert_env = make_env(c)
        assert isinstance(agent_env.observation_space, spaces.Box)  # a state set: validate() refuses O6
        n_obs, n_act = agent_env.observation_space.shape[0], agent_env.action_space.shape[0]
        self.agent = SAC(n_obs, n_act, sac_settings(c), seed=c.seed)
        self.expert = make_expert(c.expert, n_actions=n_act, hand=agent_env.hand)
        # The expert that acts in D' (and leads expert-state starts): the expert itself, or a `demonstrator`
        # whose steps D' holds as corrections of the expert's command.
        self.demonstrator = make_expert(c.demonstrator, n_act, agent_env.hand) if c.demonstrator else None
        self.rollout_buffer = ReplayBuffer(c.buffer_size, n_obs, n_act)
        self.expert_buffer = ReplayBuffer(c.buffer_size, n_obs, n_act)
        self.normalizer = ObservationNormalizer(n_obs, enabled=c.normalize_obs)
        self.test_env = make_env(c)

        obs, info = agent_env.reset(seed=c.seed)
        agent_stream = Stream(agent_env, obs, info, expert_lead=self._draw_expert_lead())
        obs, info = expert_env.reset(seed=c.seed + EXPERT_SEED_OFFSET)
        expert_stream = Stream(expert_env, obs, info)
        self.collector = Collector(
            agent_stream, expert_stream, self.expert, self._policy_action, self._draw_expert_lead, sink=self,
            residual=c.residual, demonstrator=self.demonstrator,
        )
        self.normalizer.update(agent_stream.obs)
        self.normalizer.update(expert_stream.obs)
        self.agent_episodes = self.expert_episodes = 0
        # The action noise of collection in a second process (collector="process"), where the agent's own
        # generator serves the updates only.
        self.actor_generator = torch.Generator().manual_seed(c.seed + ACTOR_SEED_OFFSET)
        self._actor: ActorProcess | None = None
        self._pending_updates = 0  # gradient steps owed to the last collected iteration (collector="process")
        if c.expert_dataset:
            self._fill_expert_buffer(c.expert_dataset)

        self.frames = 0
        self.tests = 0
        self.metrics: list[dict[str, Any]] = []
        self.recent_returns: deque[float] = deque(maxlen=10)
        self.recent_success: deque[bool] = deque(maxlen=10)
        self.last_losses: dict[str, float] = {}
        self.best_test_success = -1.0
        self.best_test_return = -math.inf  # ties in success go to the higher return
        self._lock_file: IO[str] | None = None
        self._segments: dict[str, list[dict[str, Any]]] = {name: [] for name in BUFFERS}  # saved so far
        self._q_warned = False
        self.wall_time = 0.0
        self.diverged_episodes = 0  # episodes whose physics diverged (ended there, as failures)

    # ------------------------------------------------------------------------------------------
    # Collection.
    def _fill_expert_buffer(self, path: str) -> None:
        """D' from a recorded Minari dataset instead of live expert steps (the expert stream stays idle)."""
        from prosthetic_grasp.experiments.datasets.demos import demo_transitions

        demos, _ = demo_transitions(path)
        if len(demos["obs"]) > self.expert_buffer.capacity:
            raise ValueError(
                f"{path}: {len(demos['obs'])} transitions exceed buffer_size {self.expert_buffer.capacity}"
            )
        for i in range(len(demos["obs"])):
            self.expert_buffer.add(demos["obs"][i], demos["action"][i], float(demos["reward"][i]),
                                   demos["next_obs"][i], bool(demos["terminated"][i]))  # fmt: skip
        self.normalizer.update(demos["obs"])
        self.normalizer.update(demos["next_obs"][-1:])

    def _policy_action(self, obs: np.ndarray) -> np.ndarray:
        return self.agent.act(self.normalizer(obs))

    def _draw_expert_lead(self) -> float:
        lead_distance = (self.demonstrator or self.expert).critical_distance
        return draw_expert_lead(self.config.expert_starts, lead_distance, self.starts_rng)

    @property
    def agent_stream(self) -> Stream:
        return self.collector.agent_stream

    @property
    def expert_stream(self) -> Stream:
        return self.collector.expert_stream

    def _collect(self, agent: bool) -> None:
        """One step of the agent's stream (after the expert's lead of an expert-state start) or the expert's."""
        self.collector.collect(agent)

    # The collector's sink (collection.Sink): what each step hands over.
    def store(
        self, into_expert: bool, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray,
        terminated: bool,
    ) -> None:  # fmt: skip
        """A transition into D' (`into_expert`: it holds the action the expert executed) or D."""
        (self.expert_buffer if into_expert else self.rollout_buffer).add(obs, action, reward, next_obs, terminated)

    def observe(self, obs: np.ndarray) -> None:
        self.normalizer.update(obs)

    def episode_ended(self, agent: bool, episode_return: float, success: bool) -> None:
        if agent:
            self.agent_episodes += 1
            self.recent_returns.append(episode_return)
            self.recent_success.append(success)
        else:
            self.expert_episodes += 1

    def diverged(self, message: str) -> None:
        self.diverged_episodes += 1
        print(f"warning: {self.run_dir.name}: an episode diverged and ends there ({message})", file=sys.stderr)

    # One iteration of Algorithm 1.
    def _expert_steps(self) -> int:
        """Live expert steps per iteration (none without D', or when D' comes from a dataset)."""
        c = self.config
        return c.expert_steps if c.beta > 0 and not c.expert_dataset else 0

    def _iteration(self) -> None:
        """The agent's steps into D, the expert's into D', then the gradient steps."""
        c = self.config
        if self._actor is not None:
            self._pipelined_iteration(self._actor)
            return
        for _ in range(c.policy_steps):
            self._collect(agent=True)
            self.frames += 1
        for _ in range(self._expert_steps()):
            self._collect(agent=False)
        if self.frames >= c.learning_starts:
            for _ in range(c.gradient_steps):
                self._gradient_step()

    def _pipelined_iteration(self, actor: ActorProcess) -> None:
        """The same with collection in the second process: while it takes this iteration's steps with the
        policy as it is now, the previous iteration's gradient steps run here, so the acting policy is one
        iteration's gradient steps behind the inline loop's; then the steps are replayed into D, D' and the
        normalizer in the order they happened, which the gradient steps of the next iteration see."""
        c = self.config
        actor.collect(self.agent.policy, c.policy_steps, self._expert_steps())
        self._run_pending_updates()
        for name, args in actor.receive():
            getattr(self, name)(*args)  # the Sink methods above
        self.frames += c.policy_steps
        if self.frames >= c.learning_starts:
            self._pending_updates += c.gradient_steps

    def _run_pending_updates(self) -> None:
        while self._pending_updates > 0:
            self._gradient_step()
            self._pending_updates -= 1

    def _start_actor(self) -> None:
        """Collection in a second process from exactly where this trainer's collector is."""
        streams, starts_rng, actor_generator = self._collection_state()
        start = ActorStart(config=self.config, streams=streams, starts_rng=starts_rng,
                           normalizer=self.normalizer.state_dict(), generator=actor_generator)  # fmt: skip
        self._actor = ActorProcess(start, self.agent.policy)

    def _stop_actor(self, adopt: bool) -> None:
        """Stop the second process; with `adopt`, first take its streams and generators back into this one."""
        if self._actor is None:
            return
        try:
            if adopt:
                self._run_pending_updates()
                self._load_collection(*self._actor.state())
        finally:
            self._actor.close()
            self._actor = None

    def _collection_state(self) -> tuple[bytes, Mapping[str, Any], torch.Tensor]:
        """(pickled streams, the starts' generator state, the second process's action-noise state)."""
        if self._actor is not None:
            return self._actor.state()
        streams = pickle.dumps((self.agent_stream, self.expert_stream))
        return streams, self.starts_rng.bit_generator.state, self.actor_generator.get_state()

    def _load_collection(self, streams: bytes, starts_rng: Mapping[str, Any], actor_generator: torch.Tensor) -> None:
        agent_stream, expert_stream = read_streams(streams)
        self.collector.agent_stream, self.collector.expert_stream = agent_stream, expert_stream
        self.starts_rng.bit_generator.state = starts_rng
        self.actor_generator.set_state(actor_generator)

    def _gradient_step(self) -> None:
        c = self.config
        batch = sample_mixed(self.rollout_buffer, self.expert_buffer, c.beta, c.batch_size, self.rng)
        batch = batch._replace(obs=self.normalizer(batch.obs), next_obs=self.normalizer(batch.next_obs))
        self.last_losses = self.agent.update(batch)
        self._check_q_bound()

    def q_bound(self) -> float:
        """Twice the largest discounted return the scaled reward allows, reward_scale x 1 / (1 - gamma) (rewards
        are 0 or 1 a step); the factor 2 leaves room for the entropy term of eq. (4)."""
        return 2.0 * self.config.reward_scale / (1.0 - self.config.gamma)

    def _check_q_bound(self) -> None:
        """Warn once when the policy's mean Q (-loss_pi of eq. (4), up to the entropy term) leaves `q_bound`:
        the critic is diverging (as with beta = 1), though the losses are still finite."""
        q = -self.last_losses.get("loss_pi", 0.0)
        if not self._q_warned and abs(q) > self.q_bound():
            self._q_warned = True
            print(f"warning: {self.run_dir.name}: mean Q {q:.3g} at update {self.agent.updates} is beyond "
                  f"+-{self.q_bound():.0f}, twice the largest discounted return; the critic is diverging",
                  file=sys.stderr)  # fmt: skip

    # ------------------------------------------------------------------------------------------
    def test(self) -> tuple[float, float]:
        """Mean return and success rate of the mean action over `test_episodes` episodes no training episode
        sees (fresh at each test, or the same at every test with `test_same_episodes`)."""
        c = self.config

        def mean_action(obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
            action = self.agent.act(self.normalizer(obs), deterministic=True)
            return with_correction(self.expert.act(info), action) if c.residual else action

        seed = c.seed + TEST_SEED_OFFSET + (0 if c.test_same_episodes else 1000 * self.tests)
        returns, successes = [], []
        for i in range(c.test_episodes):
            try:
                episode = run_episode(self.test_env, mean_action, seed + i)
            except PhysicsDivergenceError:  # a failure
                returns.append(0.0)
                successes.append(False)
            else:
                returns.append(episode.episode_return)
                successes.append(episode.success)
        self.tests += 1
        return float(np.mean(returns)) if returns else 0.0, float(np.mean(successes)) if successes else 0.0

    def _progress(self) -> int:
        """How much of the budget is spent, in its unit (frames or agent episodes)."""
        return self.frames if self.config.frames is not None else self.agent_episodes

    def done(self) -> bool:
        """Whether the budget is spent."""
        c = self.config
        budget = c.frames if c.frames is not None else c.episodes
        assert budget is not None  # validate() refuses a config with no budget
        return self._progress() >= budget

    def run(self, progress: bool = True) -> dict[str, Any]:
        """Train until the budget is spent; returns the last metrics row."""
        c = self.config
        self.lock()
        atomic_write_text(self.run_dir / "config.json", json.dumps(c.as_dict(), indent=1))
        total = c.frames if c.frames is not None else c.episodes
        unit = "frame" if c.frames is not None else "episode"
        bar = tqdm(
            total=total, unit=unit, disable=not progress, dynamic_ncols=True, desc=self.run_dir.name, mininterval=0.5
        )
        bar.update(self._progress())
        self._writer = self._tensorboard()
        started = time.perf_counter() - self.wall_time
        try:
            if c.collector == "process":
                self._start_actor()
            while not self.done():  # Algorithm 1, one iteration per pass
                before = self._progress()
                self._iteration()
                bar.update(self._progress() - before)
                if self.frames % c.epoch_frames < c.policy_steps:  # an epoch ended in this iteration
                    epoch = self.frames // c.epoch_frames
                    self.wall_time = time.perf_counter() - started
                    if epoch % c.test_every_epochs == 0:
                        row = self._record_test(epoch)
                        bar.set_postfix(test_return=f"{row['test_return']:.1f}", success=f"{row['test_success']:.0%}",
                                        episodes=self.agent_episodes)  # fmt: skip
                    if epoch % c.checkpoint_every_epochs == 0:
                        self.save()
            self._stop_actor(adopt=True)
            self.wall_time = time.perf_counter() - started
            if not self.metrics or self.metrics[-1]["frames"] != self.frames:
                self._record_test(self.frames / c.epoch_frames)
            self.save()
            self.save_policy(self.run_dir / "policy.pt")
            prune_checkpoints(self.run_dir, 1)  # a finished run keeps one checkpoint: enough to extend its budget
        finally:
            self._stop_actor(adopt=False)
            bar.close()
            self._writer.close()
            self.unlock()
        return self.metrics[-1]

    # ------------------------------------------------------------------------------------------
    # Records.
    def _record_test(self, epoch: float) -> dict[str, Any]:
        test_return, test_success = self.test()
        row = {
            "epoch": epoch,
            "frames": self.frames,
            "agent_episodes": self.agent_episodes,
            "expert_episodes": self.expert_episodes,
            "updates": self.agent.updates,
            "test_return": test_return,
            "test_success": test_success,
            "train_return": float(np.mean(self.recent_returns)) if self.recent_returns else 0.0,
            "train_success": float(np.mean(self.recent_success)) if self.recent_success else 0.0,
            "loss_v": self.last_losses.get("loss_v", float("nan")),
            "loss_q": self.last_losses.get("loss_q", float("nan")),
            "loss_pi": self.last_losses.get("loss_pi", float("nan")),
            "alpha": self.agent.alpha,
            "wall_time_s": round(self.wall_time, 2),
        }
        self.metrics.append(row)
        for key in ("test_return", "test_success", "train_return", "loss_v", "loss_q", "loss_pi", "alpha"):
            self._writer.add_scalar(key, row[key], self.frames)
        self._writer.flush()
        self._write_metrics_csv()
        if (test_success, test_return) > (self.best_test_success, self.best_test_return):
            self.best_test_success, self.best_test_return = test_success, test_return
            self.save_policy(self.run_dir / "best_policy.pt")
        self._write_learning_curve()
        return row

    def _tensorboard(self):
        from torch.utils.tensorboard import SummaryWriter

        return SummaryWriter(str(self.run_dir / "tensorboard"), purge_step=self.frames or None)

    def _write_metrics_csv(self) -> None:
        atomic_write_csv(self.run_dir / "metrics.csv", self.metrics, METRIC_FIELDS)

    def _write_learning_curve(self) -> None:
        from prosthetic_grasp.experiments.plots import learning_curve_png

        learning_curve_png(self.metrics, self.run_dir / "learning_curve.png", title=self.run_dir.name)

    # ------------------------------------------------------------------------------------------
    # Saving and resuming.
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly where the run is."""
        streams, starts_rng, actor_generator = self._collection_state()
        return {
            "config": self.config.as_dict(),
            "versions": package_versions(),
            "agent": self.agent.state_dict(),
            **{name: {"capacity": b.capacity, "added": b.added} for name, b in self._buffers().items()},
            "segments": {name: list(segments) for name, segments in self._segments.items()},
            "normalizer": self.normalizer.state_dict(),
            "rng": self.rng.bit_generator.state,
            "starts_rng": starts_rng,
            "actor_generator": actor_generator,
            "python_rng": random.getstate(),
            "numpy_rng": np.random.get_state(),
            "torch_rng": torch.get_rng_state(),
            "streams": streams,
            "counters": {"frames": self.frames, "tests": self.tests, "wall_time": self.wall_time,
                         "best_test_success": self.best_test_success, "best_test_return": self.best_test_return,
                         "diverged_episodes": self.diverged_episodes, "agent_episodes": self.agent_episodes,
                         "expert_episodes": self.expert_episodes, "pending_updates": self._pending_updates},
            "recent": (list(self.recent_returns), list(self.recent_success)),
            "last_losses": self.last_losses,
            "metrics": self.metrics,
        }  # fmt: skip

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what `state_dict` returned."""
        self.agent.load_state_dict(state["agent"])
        for name in BUFFERS:
            buffer, saved = getattr(self, name), state[name]
            if "segments" not in state:  # a checkpoint of 0.3 and before holds the buffers whole
                buffer.load_state_dict(saved)
                continue
            if saved["capacity"] != buffer.capacity:
                raise ValueError(f"buffer capacity {saved['capacity']} in the checkpoint, {buffer.capacity} here")
            buffer.restore(saved["added"], state["segment_data"][name])
            self._segments[name] = list(state["segments"][name])
        self.normalizer.load_state_dict(state["normalizer"])
        self.rng.bit_generator.state = state["rng"]
        random.setstate(state["python_rng"])
        np.random.set_state(state["numpy_rng"])
        torch.set_rng_state(state["torch_rng"])
        self._load_collection(
            state["streams"], state.get("starts_rng", self.starts_rng.bit_generator.state),
            state.get("actor_generator", self.actor_generator.get_state()),
        )  # fmt: skip
        counters = state["counters"]
        # Checkpoints of before collection.py (2026-12-17) counted the episodes in their streams.
        self.agent_episodes = counters.get("agent_episodes", getattr(self.agent_stream, "episodes", 0))
        self.expert_episodes = counters.get("expert_episodes", getattr(self.expert_stream, "episodes", 0))
        self._pending_updates = counters.get("pending_updates", 0)
        self.frames, self.tests = counters["frames"], counters["tests"]
        self.wall_time, self.best_test_success = counters["wall_time"], counters["best_test_success"]
        self.best_test_return = counters.get("best_test_return", -math.inf)
        self.diverged_episodes = counters.get("diverged_episodes", 0)
        self.recent_returns = deque(state["recent"][0], maxlen=10)
        self.recent_success = deque(state["recent"][1], maxlen=10)
        self.last_losses = state["last_losses"]
        self.metrics = state["metrics"]

    def _buffers(self) -> dict[str, ReplayBuffer]:
        return {name: getattr(self, name) for name in BUFFERS}

    def save(self) -> Path:
        """Write a checkpoint of the whole run: the buffers' new transitions as segments, then the rest."""
        for name in BUFFERS:
            buffer, segments = getattr(self, name), self._segments[name]
            held = buffer.added - buffer.size  # transitions before this one were overwritten in the ring
            segments[:] = [s for s in segments if s["end"] > held]
            start = max(segments[-1]["end"] if segments else 0, held)
            if buffer.added > start:
                segments.append(write_segment(self.run_dir, name, start, buffer.transitions(start, buffer.added)))
        return save_checkpoint(self.run_dir, self.state_dict(), self.frames, self.config.keep_checkpoints)

    def lock(self) -> None:
        """Hold the run directory for this process (released when it exits, even by SIGKILL).

        Raises RunInUseError when another live process trains the same directory.
        """
        if self._lock_file is None:
            self._lock_file = lock_run_dir(self.run_dir, f"pid {os.getpid()}")

    def unlock(self) -> None:
        """Let another trainer take the run directory (the end of `run`, normal or not)."""
        if self._lock_file is not None:
            self._lock_file.close()
            self._lock_file = None

    def resume(self) -> bool:
        """Load the newest valid checkpoint; False when there is none."""
        self.lock()
        remove_unfinished_writes(self.run_dir)
        found = load_latest_valid(self.run_dir)
        if found is None:
            return False
        self.load_state_dict(found[0])
        return True

    def save_policy(self, path: Path) -> None:
        """The policy with its observation normalization, for evaluation and export."""
        payload = policy_payload(
            self.agent.policy.state_dict(), self.normalizer, self.config.as_dict(), frames=self.frames,
            agent_episodes=self.agent_episodes, versions=package_versions(),
        )  # fmt: skip
        buf = io.BytesIO()
        torch.save(payload, buf)
        atomic_write_bytes(path, buf.getvalue())


# ----------------------------------------------------------------------------------------------
# Opening a run directory.
def start_run(config: TrainConfig, run_dir: Path | None = None) -> Trainer:
    """A trainer for a new run directory (default `default_run_dir`), which must be absent or empty."""
    run_dir = Path(run_dir) if run_dir is not None else default_run_dir(config)
    if run_dir.exists() and not run_dir.is_dir():
        raise RunDirError(f"run directory {str(run_dir)!r} is a file; choose another --out")
    if run_dir.is_dir() and any(run_dir.iterdir()):
        raise RunDirError(f"run directory {str(run_dir)!r} already holds files; continue it with --resume {run_dir} "
                          "or choose another --out")  # fmt: skip
    return Trainer(config, run_dir)


def resume_run(run_dir: Path, episodes: int | None = None, frames: int | None = None) -> tuple[Trainer, bool]:
    """A trainer continuing `run_dir` from its newest valid checkpoint (False: none, it starts over)."""
    trainer = Trainer(read_run_config(Path(run_dir), episodes=episodes, frames=frames), Path(run_dir))
    return trainer, trainer.resume()
