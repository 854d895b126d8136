"""Readers of what older versions wrote into a run directory, in one place.

A checkpoint pickles the two collection streams; their class has moved twice: 0.2's experiments/training.py
named it `_Stream`, the trainer module held it (as `_Stream`, then `Stream`) until collection.py took it on
2026-12-17. `read_streams` maps those names onto today's class. `trainer_counters` and `holds_whole_buffers` read
what a checkpoint of an older version saved of the trainer itself.
"""

from __future__ import annotations

import io
import math
import pickle
from typing import Any

from prosthetic_grasp.experiments.training.collection import Stream

_MOVED: dict[tuple[str, str], type] = {
    (module, name): Stream
    for module in ("prosthetic_grasp.experiments.training", "prosthetic_grasp.experiments.training.trainer")
    for name in ("_Stream", "Stream")
}
"""(module, class) an older checkpoint names -> the class that holds it now."""


class _CheckpointUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        return _MOVED.get((module, name)) or super().find_class(module, name)


def read_streams(data: bytes) -> Any:
    """The pickled (agent stream, expert stream) of a checkpoint of any version."""
    return _CheckpointUnpickler(io.BytesIO(data)).load()


def trainer_counters(state: dict[str, Any], agent_stream: Any, expert_stream: Any) -> dict[str, Any]:
    """A checkpoint's counters with what older versions did not save filled in as they were then: checkpoints of
    before collection.py (2026-12-17) counted the episodes in their streams; before the second process, no
    gradient steps were owed; before ties went to the higher return, before divergence was counted and before
confirmations (confirm_episodes), none."""
    counters = state["counters"]
    return {
        **counters,
        "agent_episodes": counters.get("agent_episodes", getattr(agent_stream, "episodes", 0)),
        "expert_episodes": counters.get("expert_episodes", getattr(expert_stream, "episodes", 0)),
        "pending_updates": counters.get("pending_updates", 0),
        "best_test_return": counters.get("best_test_return", -math.inf),
        "best_confirmed": tuple(counters.get("best_confirmed", (-1.0, -math.inf))),
        "diverged_episodes": counters.get("diverged_episodes", 0),
    }


def holds_whole_buffers(state: dict[str, Any]) -> bool:
    """Whether a checkpoint holds its replay buffers whole (0.3 and before) rather than as segments."""
    return "segments" not in state
