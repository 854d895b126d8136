"""best_policy.pt: the policy of the best test so far, by success and then, among equal successes, by return."""

from __future__ import annotations

from typing import Any

from prosthetic_grasp.experiments.training.records.hook import Hook, Run


class BestPolicy(Hook):
    """Keeps its bests in the trainer (`best_test_success`, `best_test_return`), which checkpoints them."""

    def tested(self, trainer: Run, row: dict[str, Any]) -> None:
        score = (row["test_success"], row["test_return"])
        if score > (trainer.best_test_success, trainer.best_test_return):
            trainer.best_test_success, trainer.best_test_return = score
            trainer.save_policy(trainer.run_dir / "best_policy.pt")
