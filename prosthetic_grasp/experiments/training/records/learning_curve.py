"""learning_curve.png, redrawn after each test."""

from __future__ import annotations

from typing import Any

from prosthetic_grasp.experiments.training.records.hook import Hook, Run


class LearningCurve(Hook):
    def tested(self, trainer: Run, row: dict[str, Any]) -> None:
        from prosthetic_grasp.experiments.plots import learning_curve_png  # (matplotlib: only once a test ran)

        learning_curve_png(trainer.metrics, trainer.run_dir / "learning_curve.png", title=trainer.run_dir.name)
