"""What a training run records, as hooks the trainer tells of its moments (in the spirit of Stable-Baselines3's
callbacks): the run's manifest, the progress bar, the critic's watchdog, the periodic tests, metrics.csv,
TensorBoard, the learning curve, the best policy and the checkpoints, each in a module of its own. A hook
overrides the moments it cares about; `default_records` is the list a run uses, in the order they are told."""

from __future__ import annotations

from prosthetic_grasp.experiments.training.records.best_policy import BestPolicy
from prosthetic_grasp.experiments.training.records.checkpoints import Checkpoints
from prosthetic_grasp.experiments.training.records.hook import Hook, Run
from prosthetic_grasp.experiments.training.records.learning_curve import LearningCurve
from prosthetic_grasp.experiments.training.records.metrics_csv import MetricsCSV
from prosthetic_grasp.experiments.training.records.periodic_tests import PeriodicTests
from prosthetic_grasp.experiments.training.records.progress_bar import ProgressBar
from prosthetic_grasp.experiments.training.records.q_watchdog import QWatchdog
from prosthetic_grasp.experiments.training.records.run_manifest import RunManifest
from prosthetic_grasp.experiments.training.records.tensorboard_log import TensorBoardLog

__all__ = ["Hook", "Run", "default_records"]


def default_records(progress: bool = True) -> list[Hook]:
    """The hooks of a training run: tests before checkpoints, so a checkpoint holds the test just run."""
    return [RunManifest(), ProgressBar(progress), QWatchdog(), TensorBoardLog(), MetricsCSV(), BestPolicy(),
            LearningCurve(), PeriodicTests(), Checkpoints()]  # fmt: skip
