"""The periodic tests: every `test_every_epochs` epochs, and once at the end (unless the last epoch's test was at
the run's last frame)."""

from __future__ import annotations

from prosthetic_grasp.experiments.training.records.hook import Hook, Run


class PeriodicTests(Hook):
    def epoch_ended(self, trainer: Run, epoch: int) -> None:
        if epoch % trainer.config.test_every_epochs == 0:
            trainer.record_test(epoch)

    def finished(self, trainer: Run) -> None:
        if not trainer.metrics or trainer.metrics[-1]["frames"] != trainer.frames:
            trainer.record_test(trainer.frames / trainer.config.epoch_frames)
