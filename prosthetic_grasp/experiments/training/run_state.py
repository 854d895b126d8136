"""A trainer's whole state, saved into and restored from its run directory's checkpoints: the learner, the
buffers (as segments written once), the normalizer, every generator, the collection streams, the counters and the
metrics so far; and its policy file. What older versions saved differently is read by compat.py."""

from __future__ import annotations

import io
import random
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import torch

from prosthetic_grasp.experiments.atomic_files import atomic_write_bytes, remove_unfinished_writes
from prosthetic_grasp.experiments.training.checkpoint import (
    load_latest_valid,
    package_versions,
    save_checkpoint,
    write_segment,
)
from prosthetic_grasp.experiments.training.compat import holds_whole_buffers, trainer_counters
from prosthetic_grasp.experiments.training.trained_policy import policy_payload

Trainer = Any
"""A trainer.Trainer (which imports this module)."""

BUFFERS: tuple[str, ...] = ("rollout_buffer", "expert_buffer")
"""The trainer's replay buffers, D and D' (checkpointed as segments under these names)."""

COUNTERS: tuple[str, ...] = ("frames", "tests", "wall_time", "best_test_success", "best_test_return",
                             "best_confirmed", "diverged_episodes", "agent_episodes", "expert_episodes")  # fmt: skip
"""The trainer's counters a checkpoint holds (and `pending_updates`, the gradient steps owed)."""


def trainer_state(t: Trainer) -> dict[str, Any]:
    """Everything needed to continue exactly where the run is."""
    streams, starts_rng, actor_generator = t.collection_state()
    buffers = {name: getattr(t, name) for name in BUFFERS}
    return {
        "config": t.config.as_dict(),
        "versions": package_versions(),
        "agent": t.agent.state_dict(),
        **{name: {"capacity": b.capacity, "added": b.added} for name, b in buffers.items()},
        "segments": {name: list(segments) for name, segments in t.segments.items()},
        "normalizer": t.normalizer.state_dict(),
        "rng": t.rng.bit_generator.state,
        "starts_rng": starts_rng,
        "actor_generator": actor_generator,
        "python_rng": random.getstate(),
        "numpy_rng": np.random.get_state(),
        "torch_rng": torch.get_rng_state(),
        "streams": streams,
        "counters": {**{name: getattr(t, name) for name in COUNTERS}, "pending_updates": t.pending_updates},
        "recent": (list(t.recent_returns), list(t.recent_success)),
        "last_losses": t.last_losses,
        "metrics": t.metrics,
    }


def load_trainer_state(t: Trainer, state: dict[str, Any]) -> None:
    """Restore what `trainer_state` returned (or an older version's checkpoint)."""
    t.agent.load_state_dict(state["agent"])
    for name in BUFFERS:
        buffer, saved = getattr(t, name), state[name]
        if holds_whole_buffers(state):
            buffer.load_state_dict(saved)
            continue
        if saved["capacity"] != buffer.capacity:
            raise ValueError(f"buffer capacity {saved['capacity']} in the checkpoint, {buffer.capacity} here")
        buffer.restore(saved["added"], state["segment_data"][name])
        t.segments[name] = list(state["segments"][name])
    t.normalizer.load_state_dict(state["normalizer"])
    t.rng.bit_generator.state = state["rng"]
    random.setstate(state["python_rng"])
    np.random.set_state(state["numpy_rng"])
    torch.set_rng_state(state["torch_rng"])
    t.load_collection(
        state["streams"], state.get("starts_rng", t.starts_rng.bit_generator.state),
        state.get("actor_generator", t.actor_generator.get_state()),
    )  # fmt: skip
    counters = trainer_counters(state, t.agent_stream, t.expert_stream)
    for name in COUNTERS:
        setattr(t, name, counters[name])
    t.pending_updates = counters["pending_updates"]
    t.recent_returns = deque(state["recent"][0], maxlen=10)
    t.recent_success = deque(state["recent"][1], maxlen=10)
    t.last_losses = state["last_losses"]
    t.metrics = state["metrics"]


def save_run(t: Trainer) -> Path:
    """Write a checkpoint of the whole run: the buffers' new transitions as segments, then the rest."""
    for name in BUFFERS:
        buffer, segments = getattr(t, name), t.segments[name]
        held = buffer.added - buffer.size  # transitions before this one were overwritten in the ring
        segments[:] = [s for s in segments if s["end"] > held]
        start = max(segments[-1]["end"] if segments else 0, held)
        if buffer.added > start:
            segments.append(write_segment(t.run_dir, name, start, buffer.transitions(start, buffer.added)))
    return save_checkpoint(t.run_dir, trainer_state(t), t.frames, t.config.keep_checkpoints)


def resume_run_state(t: Trainer) -> bool:
    """Load the newest valid checkpoint of `t`'s run directory (unfinished writes removed first); False: none."""
    remove_unfinished_writes(t.run_dir)
    found = load_latest_valid(t.run_dir)
    if found is None:
        return False
    load_trainer_state(t, found[0])
    return True


def save_policy_file(t: Trainer, path: Path) -> None:
    """`t`'s policy with its observation normalization, its config and how far it trained (policy.pt)."""
    payload = policy_payload(t.agent.policy.state_dict(), t.normalizer, t.config.as_dict(), frames=t.frames,
                             agent_episodes=t.agent_episodes, versions=package_versions())  # fmt: skip
    buf = io.BytesIO()
    torch.save(payload, buf)
    atomic_write_bytes(path, buf.getvalue())
