"""A hook: one record of a training run, told of the trainer's moments (records/__init__.py lists them); and `Run`,
what a hook sees of the trainer."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from prosthetic_grasp.experiments.training.config import TrainConfig


class Run(Protocol):
    """What a hook sees of the trainer (trainer.Trainer is one)."""

    config: TrainConfig
    run_dir: Path
    metrics: list[dict[str, Any]]
    frames: int
    agent_episodes: int
    best_test_success: float
    best_test_return: float
    best_confirmed: tuple[float, float]
    agent: Any

    def progress(self) -> int: ...

    def record_test(self, epoch: float) -> dict[str, Any]: ...

    def save(self) -> Path: ...

    def save_policy(self, path: Path) -> None: ...

    def score(self, episodes: int, seed: int) -> tuple[float, float]: ...


class Hook:
    """One record of a run. Each moment does nothing unless overridden."""

    def started(self, trainer: Run) -> None:
        """`run` begins (or resumes): the run directory is locked and config.json written."""

    def advanced(self, trainer: Run, progress: int) -> None:
        """An iteration of Algorithm 1 spent `progress` more of the budget (frames or agent episodes)."""

    def updated(self, trainer: Run, losses: dict[str, float]) -> None:
        """A gradient step ran; `losses` are its (trainer.last_losses)."""

    def epoch_ended(self, trainer: Run, epoch: int) -> None:
        """An epoch (`epoch_frames` frames) ended with this iteration."""

    def tested(self, trainer: Run, row: dict[str, Any]) -> None:
        """A test ran; `row` is its line of metrics.csv, already in trainer.metrics."""

    def finished(self, trainer: Run) -> None:
        """The budget is spent (collection is back in this process)."""

    def closed(self, trainer: Run) -> None:
        """`run` ends, normally or not."""
