"""Checkpoints every `checkpoint_every_epochs` epochs (the newest `keep_checkpoints` kept); at the end a last one,
policy.pt, and only that checkpoint left: enough to extend the run's budget."""

from __future__ import annotations

from prosthetic_grasp.experiments.training.checkpoint import prune_checkpoints
from prosthetic_grasp.experiments.training.records.hook import Hook, Run


class Checkpoints(Hook):
    def epoch_ended(self, trainer: Run, epoch: int) -> None:
        if epoch % trainer.config.checkpoint_every_epochs == 0:
            trainer.save()

    def finished(self, trainer: Run) -> None:
        trainer.save()
        trainer.save_policy(trainer.run_dir / "policy.pt")
        prune_checkpoints(trainer.run_dir, 1)
