"""A warning, once, when the critic diverges: the policy's mean Q (-loss_pi of eq. (4), up to the entropy term)
beyond `q_bound`, though the losses are still finite (as with beta = 1)."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from prosthetic_grasp.experiments.training.records.hook import Hook, Run

if TYPE_CHECKING:
    from prosthetic_grasp.experiments.training.config import TrainConfig


def q_bound(config: TrainConfig) -> float:
    """Twice the largest discounted return the scaled reward allows, reward_scale x 1 / (1 - gamma) (rewards are 0
    or 1 a step); the factor 2 leaves room for the entropy term of eq. (4)."""
    return 2.0 * config.reward_scale / (1.0 - config.gamma)


class QWatchdog(Hook):
    def __init__(self) -> None:
        self.warned = False

    def updated(self, trainer: Run, losses: dict[str, float]) -> None:
        q, bound = -losses.get("loss_pi", 0.0), q_bound(trainer.config)
        if not self.warned and abs(q) > bound:
            self.warned = True
            print(f"warning: {trainer.run_dir.name}: mean Q {q:.3g} at update {trainer.agent.updates} is beyond "
                  f"+-{bound:.0f}, twice the largest discounted return; the critic is diverging",
                  file=sys.stderr)  # fmt: skip
