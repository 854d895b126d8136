"""Experience collection of Algorithm 1: the agent's and the expert's environment streams, and what each of
their steps hands to the learner (a transition for D or D', an observation for the normalizer, an episode's
end), through a `Sink`.

The trainer collects inline (the paper's sequential loop, `collector="inline"`) or in a second process
(`collector="process"`, `ActorProcess`), which runs the same `Collector` and records what it hands over, for
the trainer to replay in the same order.
"""

from __future__ import annotations

import contextlib
import pickle
import signal
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, cast

import numpy as np
import torch
import torch.multiprocessing as mp
from torch.nn.utils import parameters_to_vector, vector_to_parameters

from prosthetic_grasp.agent.normalization import ObservationNormalizer
from prosthetic_grasp.agent.replay_buffer import ReplayBuffer
from prosthetic_grasp.agent.sac import policy_action
from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError, ProstheticGraspEnv
from prosthetic_grasp.experiments.training.config import TrainConfig
from prosthetic_grasp.experiments.training.trained_policy import policy_network
from prosthetic_grasp.expert.scripted_expert import make_expert, with_correction

ACTOR_SEED_OFFSET = 4_000_037  # the action noise of a second-process collector


@dataclass
class Stream:
    """One environment collecting transitions: its env, current observation and info, the episode's return."""

    env: ProstheticGraspEnv
    obs: np.ndarray
    info: dict
    episode_return: float = 0.0
    expert_lead: float = 0.0  # the expert acts while the normalized distance is above this (0: never)


def draw_expert_lead(expert_starts: float, critical_distance: float, rng: np.random.Generator) -> float:
    """For an expert-state start (probability `expert_starts`), the normalized distance at which the agent
    takes over, uniform between the expert's closing distance and 1 so that the agent always makes the grasp;
    else 0 (no lead)."""
    if expert_starts <= 0 or rng.random() >= expert_starts:
        return 0.0
    return float(rng.uniform(critical_distance, 1.0))


class Sink(Protocol):
    """What collection hands to the learner, in the order it happens."""

    def store(
        self, into_expert: bool, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray,
        terminated: bool,
    ) -> None:  # fmt: skip
        """A transition for D' (`into_expert`) or D."""

    def observe(self, obs: np.ndarray) -> None:
        """An observation for the running normalization."""

    def episode_ended(self, agent: bool, episode_return: float, success: bool) -> None:
        """An episode of the agent's (`agent`) or the expert's stream ended."""

    def diverged(self, message: str) -> None:
        """An episode's physics diverged; it ended there as a failure."""


class Collector:
    """The agent's stream (led by the expert for an expert-state start) and the expert's stream.

    With `residual`, the agent's action is a correction added to the expert's command (what the environment
    executes), and the expert's own steps go into D' as corrections of zero; with a `demonstrator` too, the
    demonstrator acts in the expert's place and D' holds the corrections that turn the expert's command into
    the demonstrator's (clipped to [-1, 1]; the command executed is the expert's plus that correction).
    """

    def __init__(
        self, agent_stream: Stream, expert_stream: Stream, expert: Callable[..., np.ndarray],
        act: Callable[[np.ndarray], np.ndarray], draw_expert_lead: Callable[[], float], sink: Sink,
        residual: bool = False, demonstrator: Callable[..., np.ndarray] | None = None,
    ) -> None:  # fmt: skip
        if demonstrator is not None and not residual:
            raise ValueError("a demonstrator beside the expert needs residual (without it, it is the expert)")
        self.agent_stream, self.expert_stream = agent_stream, expert_stream
        self.expert, self.act, self.draw_expert_lead, self.sink = expert, act, draw_expert_lead, sink
        self.residual, self.demonstrator = residual, demonstrator

    def collect(self, agent: bool) -> None:
        """One step of the agent's stream (after the expert's lead of an expert-state start) or the expert's."""
        stream = self.agent_stream if agent else self.expert_stream
        if agent:
            while stream.info["normalized_distance"] > stream.expert_lead > 0:
                self._expert_step(stream)
            stream.expert_lead = 0.0
            action = self.act(stream.obs)
            command = with_correction(self.expert(stream.obs, stream.info), action) if self.residual else action
            self._step(stream, False, command, action)
        else:
            self._expert_step(stream)

    def _expert_step(self, stream: Stream) -> None:
        """A step of the expert into D' (its command, or a correction of zero when the agent is residual), or
        of the demonstrator (as a correction of the expert's command)."""
        command = self.expert(stream.obs, stream.info)
        if self.demonstrator is not None:
            correction = np.clip(self.demonstrator(stream.obs, stream.info) - command, -1.0, 1.0).astype(np.float32)
            self._step(stream, True, with_correction(command, correction), correction)
            return
        self._step(stream, True, command, np.zeros_like(command) if self.residual else command)

    def _step(self, stream: Stream, into_expert: bool, command: np.ndarray, action: np.ndarray) -> None:
        """Execute `command`; the transition stored holds `action` (the learner's action space)."""
        sink = self.sink
        try:
            observed, reward, terminated, truncated, info = stream.env.step(command)
            next_obs = cast(np.ndarray, observed)  # a state set (validate() refuses O6)
        except PhysicsDivergenceError as exc:  # the episode ends here, a failure; its transitions so far are kept
            sink.diverged(str(exc))
            next_obs, reward, terminated, truncated, info = stream.obs, 0.0, True, False, {"is_success": False}
        else:
            sink.store(into_expert, stream.obs, action, float(reward), next_obs, terminated)
            sink.observe(next_obs)
        stream.episode_return += reward
        if terminated or truncated:
            agent = stream is self.agent_stream
            sink.episode_ended(agent, stream.episode_return, bool(info["is_success"]))
            if agent:
                stream.expert_lead = self.draw_expert_lead()
            stream.episode_return = 0.0
            observed, info = stream.env.reset()
            next_obs = cast(np.ndarray, observed)
            sink.observe(next_obs)
        stream.obs, stream.info = next_obs, info


# ----------------------------------------------------------------------------------------------
# Collection in a second process.
@dataclass
class ActorStart:
    """What the second process needs to continue the trainer's collection exactly: the trainer's config,
    its streams (pickled), the draws of expert-state starts, the normalizer and the actor's
    action noise."""

    config: TrainConfig
    streams: bytes
    starts_rng: Mapping[str, Any]
    normalizer: dict
    generator: torch.Tensor


class _Recorder:
    """A sink that keeps the normalizer of the second process current and records every call for the trainer."""

    def __init__(self, normalizer: ObservationNormalizer) -> None:
        self.normalizer = normalizer
        self.calls: list[tuple[str, tuple]] = []

    def store(self, *args: Any) -> None:
        self.calls.append(("store", args))

    def observe(self, obs: np.ndarray) -> None:
        self.normalizer.update(obs)
        self.calls.append(("observe", (obs,)))

    def episode_ended(self, *args: Any) -> None:
        self.calls.append(("episode_ended", args))

    def diverged(self, message: str) -> None:
        self.calls.append(("diverged", (message,)))


def _actor_main(conn: Any, start: ActorStart, weights: torch.Tensor) -> None:
    """The second process: on ("collect", agent steps, expert steps) act with the policy in `weights`, answer
    with the recorded calls; on ("state",) answer with what a checkpoint needs; stop on ("stop",) or EOF."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the trainer, which stops this process
    torch.set_num_threads(1)
    try:
        c = start.config
        agent_stream, expert_stream = pickle.loads(start.streams)
        n_obs, n_act = agent_stream.obs.shape[0], agent_stream.env.action_space.shape[0]
        policy = policy_network(c.as_dict(), n_obs, n_act, bf16=c.bf16)  # the trainer's (sac_settings)
        policy.requires_grad_(False)
        normalizer = ObservationNormalizer(n_obs)
        normalizer.load_state_dict(start.normalizer)
        generator = torch.Generator()
        generator.set_state(start.generator)
        starts_rng = np.random.default_rng()
        starts_rng.bit_generator.state = start.starts_rng
        hand = agent_stream.env.hand
        expert = make_expert(c.expert, n_actions=n_act, hand=hand)
        demonstrator = make_expert(c.demonstrator, n_act, hand) if c.demonstrator else None
        lead_distance = (demonstrator or expert).critical_distance
        recorder = _Recorder(normalizer)
        collector = Collector(
            agent_stream, expert_stream, expert, lambda obs: policy_action(policy, normalizer(obs), generator),
            lambda: draw_expert_lead(c.expert_starts, lead_distance, starts_rng), recorder, c.residual,
            demonstrator,
        )  # fmt: skip
        while True:
            try:
                message = conn.recv()
            except EOFError:
                return
            if message[0] == "collect":
                vector_to_parameters(weights, policy.parameters())
                for _ in range(message[1]):
                    collector.collect(agent=True)
                for _ in range(message[2]):
                    collector.collect(agent=False)
                conn.send(("ok", recorder.calls))
                recorder.calls = []
            elif message[0] == "state":
                streams = pickle.dumps((collector.agent_stream, collector.expert_stream))
                conn.send(("ok", (streams, starts_rng.bit_generator.state, generator.get_state())))
            else:
                return
    except (BrokenPipeError, ConnectionResetError):  # the trainer is gone
        return
    except Exception:  # noqa: BLE001 - reported to the trainer, which raises it
        with contextlib.suppress(OSError):
            conn.send(("error", traceback.format_exc()))


class ActorProcess:
    """The trainer's collector in a second process, acting with a copy of the policy that the trainer sends
    before each iteration (`collect`), while the trainer runs its gradient steps; `receive` then gives the
    iteration's sink calls."""

    def __init__(self, start: ActorStart, policy: torch.nn.Module) -> None:
        ctx = mp.get_context("spawn")  # a clean interpreter: no forked OpenMP or MuJoCo state
        self._weights = parameters_to_vector(policy.parameters()).detach().clone().share_memory_()
        self._conn, child = ctx.Pipe()
        self._process = ctx.Process(target=_actor_main, args=(child, start, self._weights), daemon=True)
        self._process.start()
        child.close()

    def collect(self, policy: torch.nn.Module, agent_steps: int, expert_steps: int) -> None:
        """Start one iteration's collection with the policy's current weights (returns at once)."""
        with torch.no_grad():
            self._weights.copy_(parameters_to_vector(policy.parameters()))
        self._send(("collect", agent_steps, expert_steps))

    def receive(self) -> list[tuple[str, tuple]]:
        """The sink calls of the iteration started by `collect`, in order (waits for them)."""
        return cast(list, self._answer())

    def state(self) -> tuple[bytes, Mapping[str, Any], torch.Tensor]:
        """(pickled streams, the starts' generator state, the action noise's state) for a checkpoint."""
        self._send(("state",))
        return cast(tuple, self._answer())

    def _send(self, message: tuple) -> None:
        try:
            self._conn.send(message)
        except (BrokenPipeError, ConnectionResetError):
            self._answer()  # raises what the process reported before it ended, or that it died
            raise

    def _answer(self) -> object:
        try:
            kind, payload = self._conn.recv()
        except EOFError:
            raise RuntimeError(f"the collecting process died (exit code {self._process.exitcode})") from None
        if kind == "error":
            raise RuntimeError(f"the collecting process failed:\n{payload}")
        return payload

    def close(self) -> None:
        """Stop the process (at once, whatever it is doing)."""
        with contextlib.suppress(BrokenPipeError, OSError):
            self._conn.send(("stop",))
        self._process.join(timeout=5)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()
        self._conn.close()


def fill_from_dataset(buffer: ReplayBuffer, normalizer: ObservationNormalizer, path: str) -> None:
    """An expert buffer D' filled from a recorded Minari dataset (`expert_dataset`; the expert stream then stays
    idle), its observations shown to the normalizer; ValueError if they exceed the buffer."""
    from prosthetic_grasp.experiments.datasets.demos import demo_transitions  # (minari: only where it is asked for)

    demos, _ = demo_transitions(path)
    if len(demos["obs"]) > buffer.capacity:
        raise ValueError(f"{path}: {len(demos['obs'])} transitions exceed buffer_size {buffer.capacity}")
    for i in range(len(demos["obs"])):
        buffer.add(demos["obs"][i], demos["action"][i], float(demos["reward"][i]), demos["next_obs"][i],
                   bool(demos["terminated"][i]))  # fmt: skip
    normalizer.update(demos["obs"])
    normalizer.update(demos["next_obs"][-1:])
