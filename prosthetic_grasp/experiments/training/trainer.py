"""The training loop of Algorithm 1: SAC with a rollout buffer D and an expert buffer D' mixed at ratio beta.

This is the one place that wires the environment, the scripted expert and the learner together.
"""

from __future__ import annotations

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

from prosthetic_grasp.agent.normalization import ObservationNormalizer
from prosthetic_grasp.agent.replay_buffer import ReplayBuffer, sample_mixed
from prosthetic_grasp.agent.sac import INITIAL_ALPHA, SAC, SACSettings
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.rollout import scored_episode
from prosthetic_grasp.experiments.training.collection import (
    ACTOR_SEED_OFFSET,
    ActorProcess,
    ActorStart,
    Collector,
    Stream,
    draw_expert_lead,
    fill_from_dataset,
)
from prosthetic_grasp.experiments.training.compat import read_streams
from prosthetic_grasp.experiments.training.config import TrainConfig
from prosthetic_grasp.experiments.training.records import Hook, default_records
from prosthetic_grasp.experiments.training.run_dir import RunDirError, default_run_dir, lock_run_dir, read_run_config
from prosthetic_grasp.experiments.training.run_state import (
    BUFFERS,
    load_trainer_state,
    resume_run_state,
    save_policy_file,
    save_run,
    trainer_state,
)
from prosthetic_grasp.expert.scripted_expert import make_expert, with_correction

EXPERT_SEED_OFFSET = 1_000_003  # the expert's environment draws its own reaches
STARTS_SEED_OFFSET = 3_000_017  # the draws of expert-state starts
TEST_SEED_OFFSET = 2_000_003  # test episodes use fresh reaches no training episode sees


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
        initial_alpha=INITIAL_ALPHA, critic_ensemble=config.critic_ensemble, crossq=config.crossq,
        correction_weight=config.correction_weight,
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
        self.pending_updates = 0  # gradient steps owed to the last collected iteration (collector="process")
        if c.expert_dataset:  # D' from a recorded Minari dataset instead of live expert steps
            fill_from_dataset(self.expert_buffer, self.normalizer, c.expert_dataset)

        self.frames = 0
        self.tests = 0
        self.metrics: list[dict[str, Any]] = []
        self.recent_returns: deque[float] = deque(maxlen=10)
        self.recent_success: deque[bool] = deque(maxlen=10)
        self.last_losses: dict[str, float] = {}
        self.best_test_success = -1.0
        self.best_test_return = -math.inf  # ties in success go to the higher return
        self.best_confirmed: tuple[float, float] = (-1.0, -math.inf)  # the kept policy's, with confirm_episodes
        self._lock_file: IO[str] | None = None
        self.segments: dict[str, list[dict[str, Any]]] = {name: [] for name in BUFFERS}  # saved so far
        self.wall_time = 0.0
        self.diverged_episodes = 0  # episodes whose physics diverged (ended there, as failures)
        self.records: list[Hook] = []  # what `run` tells of its moments (records/)

    # Collection.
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
            self.collector.collect(agent=True)  # (after the expert's lead of an expert-state start)
            self.frames += 1
        for _ in range(self._expert_steps()):
            self.collector.collect(agent=False)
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
            self.pending_updates += c.gradient_steps

    def _run_pending_updates(self) -> None:
        while self.pending_updates > 0:
            self._gradient_step()
            self.pending_updates -= 1

    def _start_actor(self) -> None:
        """Collection in a second process from exactly where this trainer's collector is."""
        streams, starts_rng, actor_generator = self.collection_state()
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
                self.load_collection(*self._actor.state())
        finally:
            self._actor.close()
            self._actor = None

    def collection_state(self) -> tuple[bytes, Mapping[str, Any], torch.Tensor]:
        """(pickled streams, the starts' generator state, the second process's action-noise state)."""
        if self._actor is not None:
            return self._actor.state()
        streams = pickle.dumps((self.agent_stream, self.expert_stream))
        return streams, self.starts_rng.bit_generator.state, self.actor_generator.get_state()

    def load_collection(self, streams: bytes, starts_rng: Mapping[str, Any], actor_generator: torch.Tensor) -> None:
        agent_stream, expert_stream = read_streams(streams)
        self.collector.agent_stream, self.collector.expert_stream = agent_stream, expert_stream
        self.starts_rng.bit_generator.state = starts_rng
        self.actor_generator.set_state(actor_generator)

    def _gradient_step(self) -> None:
        c = self.config
        batch = sample_mixed(self.rollout_buffer, self.expert_buffer, c.beta, c.batch_size, self.rng)
        batch = batch._replace(obs=self.normalizer(batch.obs), next_obs=self.normalizer(batch.next_obs))
        self.last_losses = self.agent.update(batch)
        self._tell("updated", self.last_losses)

    def test(self) -> tuple[float, float]:
        """Mean return and success rate of the mean action over `test_episodes` episodes no training episode
        sees (fresh at each test, or the same at every test with `test_same_episodes`)."""
        c = self.config
        seed = c.seed + TEST_SEED_OFFSET + (0 if c.test_same_episodes else 1000 * self.tests)
        self.tests += 1
        return self.score(c.test_episodes, seed)

    def score(self, episodes: int, seed: int) -> tuple[float, float]:
        """Mean return and success rate of the policy's mean action over `episodes` episodes from `seed` on (a
        diverged episode counts as a failure with return 0)."""

        def mean_action(obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
            action = self.agent.act(self.normalizer(obs), deterministic=True)
            return with_correction(self.expert.act(info), action) if self.config.residual else action

        returns, successes = [], []
        for i in range(episodes):
            episode = scored_episode(self.test_env, mean_action, seed + i)
            returns.append(episode.episode_return)
            successes.append(episode.success)
        return float(np.mean(returns)) if returns else 0.0, float(np.mean(successes)) if successes else 0.0

    def progress(self) -> int:
        """How much of the budget is spent, in its unit (frames or agent episodes)."""
        return self.frames if self.config.frames is not None else self.agent_episodes

    def done(self) -> bool:
        """Whether the budget is spent."""
        c = self.config
        budget = c.frames if c.frames is not None else c.episodes
        assert budget is not None  # validate() refuses a config with no budget
        return self.progress() >= budget

    def run(self, progress: bool = True, records: list[Hook] | None = None) -> dict[str, Any]:
        """Train until the budget is spent, telling `records` (default: `default_records(progress)`) of each
        moment; returns the last metrics row."""
        c = self.config
        self.records = default_records(progress) if records is None else records
        self.lock()
        atomic_write_text(self.run_dir / "config.json", json.dumps(c.as_dict(), indent=1))
        started = time.perf_counter() - self.wall_time
        try:
            self._tell("started")
            if c.collector == "process":
                self._start_actor()
            while not self.done():  # Algorithm 1, one iteration per pass
                before = self.progress()
                self._iteration()
                self._tell("advanced", self.progress() - before)
                if self.frames % c.epoch_frames < c.policy_steps:  # an epoch ended in this iteration
                    self.wall_time = time.perf_counter() - started
                    self._tell("epoch_ended", self.frames // c.epoch_frames)
            self._stop_actor(adopt=True)
            self.wall_time = time.perf_counter() - started
            self._tell("finished")
        finally:
            self._stop_actor(adopt=False)
            self._tell("closed")
            self.unlock()
        return self.metrics[-1]

    def _tell(self, moment: str, *args: Any) -> None:
        for record in self.records:
            getattr(record, moment)(self, *args)

    def record_test(self, epoch: float) -> dict[str, Any]:
        """Test the policy now (`test`) and tell the records its row of metrics.csv."""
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
        self._tell("tested", row)
        return row

    # Saving and resuming.
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly where the run is (run_state.py)."""
        return trainer_state(self)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what `state_dict` returned, or an older version's checkpoint."""
        load_trainer_state(self, state)

    def save(self) -> Path:
        """Write a checkpoint of the whole run (run_state.save_run)."""
        return save_run(self)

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
        return resume_run_state(self)

    def save_policy(self, path: Path) -> None:
        """The policy with its observation normalization, for evaluation and export (run_state.py)."""
        save_policy_file(self, path)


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
