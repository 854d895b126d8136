"""Readers of what older versions wrote into a run directory, in one place.

A checkpoint pickles the two collection streams; their class has moved twice: 0.2's experiments/training.py
named it `_Stream`, the trainer module held it (as `_Stream`, then `Stream`) until collection.py took it on
2026-12-17. `read_streams` maps those names onto today's class.
"""

from __future__ import annotations

import io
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
