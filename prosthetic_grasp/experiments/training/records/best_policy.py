"""best_policy.pt: the policy of the best test so far, by success and then, among equal successes, by return.

With `confirm_episodes` > 0 a test is only a candidate: a policy that beats the best test so far runs
`confirm_episodes` more episodes (the same ones at each confirmation, none of them a test's or training's) and
replaces the kept policy only where its success there is at least the kept one's; at the end the final policy
is confirmed too and kept on the same terms, so the kept policy is never below the final one on those episodes.
Ties in success go to the newer policy (the one trained longer): among policies that grasp all 30, the return
picked older ones that 100 fresh episodes then found worse (docs/benchmarks.md). A small test (10 episodes)
alone can keep a policy worse than the last one (issue 43).
"""

from __future__ import annotations

from typing import Any

from prosthetic_grasp.experiments.training.records.hook import Hook, Run

CONFIRM_SEED_OFFSET = 3_000_007  # confirmation episodes: their own reaches, below the tests' 2,000,003 + 1000 k


def confirm(trainer: Run) -> tuple[float, float]:
    """(success, return) of the policy now over the confirmation episodes."""
    mean_return, success = trainer.score(trainer.config.confirm_episodes, trainer.config.seed + CONFIRM_SEED_OFFSET)
    return success, mean_return


class BestPolicy(Hook):
    """Keeps its bests in the trainer (`best_test_success`, `best_test_return`, `best_confirmed`), which
    checkpoints them."""

    def __init__(self) -> None:
        self._confirmed: tuple[int, tuple[float, float]] | None = None  # (gradient steps, result) of the last

    def _confirm(self, trainer: Run) -> tuple[float, float]:
        """`confirm`, once per policy: the final test after the end's confirmation reuses it."""
        if self._confirmed is None or self._confirmed[0] != trainer.agent.updates:
            self._confirmed = (trainer.agent.updates, confirm(trainer))
        return self._confirmed[1]

    def tested(self, trainer: Run, row: dict[str, Any]) -> None:
        score = (row["test_success"], row["test_return"])
        if score <= (trainer.best_test_success, trainer.best_test_return):
            return
        trainer.best_test_success, trainer.best_test_return = score
        if trainer.config.confirm_episodes:
            confirmed = self._confirm(trainer)
            if confirmed[0] < trainer.best_confirmed[0]:
                return  # the test was luck: the kept policy stays
            trainer.best_confirmed = confirmed
        trainer.save_policy(trainer.run_dir / "best_policy.pt")

    def finished(self, trainer: Run) -> None:
        if trainer.config.confirm_episodes:
            confirmed = self._confirm(trainer)
            if confirmed[0] >= trainer.best_confirmed[0]:
                trainer.best_confirmed = confirmed
                trainer.save_policy(trainer.run_dir / "best_policy.pt")
