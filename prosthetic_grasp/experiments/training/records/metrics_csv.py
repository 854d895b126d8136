"""metrics.csv: one row per test (METRIC_FIELDS), rewritten atomically after each."""

from __future__ import annotations

from typing import Any

from prosthetic_grasp.experiments.atomic_files import atomic_write_csv
from prosthetic_grasp.experiments.training.records.hook import Hook, Run

METRIC_FIELDS = (
    "epoch", "frames", "agent_episodes", "expert_episodes", "updates", "test_return", "test_success",
    "train_return", "train_success", "loss_v", "loss_q", "loss_pi", "alpha", "wall_time_s",
)  # fmt: skip


class MetricsCSV(Hook):
    def tested(self, trainer: Run, row: dict[str, Any]) -> None:
        atomic_write_csv(trainer.run_dir / "metrics.csv", trainer.metrics, METRIC_FIELDS)
