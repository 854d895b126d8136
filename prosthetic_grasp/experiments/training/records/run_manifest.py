"""manifest.json in the run directory: the command, commit, package version, machine and date of each start or
resume of the run, with its config (experiments/training/manifest.py)."""

from __future__ import annotations

from prosthetic_grasp.experiments.training.manifest import write_manifest
from prosthetic_grasp.experiments.training.records.hook import Hook, Run


class RunManifest(Hook):
    def started(self, trainer: Run) -> None:
        write_manifest(trainer.run_dir, trainer.config.as_dict())
