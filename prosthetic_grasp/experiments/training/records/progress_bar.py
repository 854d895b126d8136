"""The progress bar a person watches: the budget spent, and the last test's return and success."""

from __future__ import annotations

from typing import Any

from tqdm import tqdm

from prosthetic_grasp.experiments.training.records.hook import Hook, Run


class ProgressBar(Hook):
    """tqdm over the run's budget (frames or agent episodes); `shown` False: nothing is drawn."""

    def __init__(self, shown: bool = True) -> None:
        self.shown = shown
        self.bar: tqdm | None = None

    def started(self, trainer: Run) -> None:
        c = trainer.config
        total, unit = (c.frames, "frame") if c.frames is not None else (c.episodes, "episode")
        self.bar = tqdm(total=total, unit=unit, disable=not self.shown, dynamic_ncols=True, desc=trainer.run_dir.name,
                        mininterval=0.5)  # fmt: skip
        self.bar.update(trainer.progress())

    def advanced(self, trainer: Run, progress: int) -> None:
        if self.bar is not None:
            self.bar.update(progress)

    def tested(self, trainer: Run, row: dict[str, Any]) -> None:
        if self.bar is not None:
            self.bar.set_postfix(test_return=f"{row['test_return']:.1f}", success=f"{row['test_success']:.0%}",
                                 episodes=trainer.agent_episodes)  # fmt: skip

    def closed(self, trainer: Run) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
