"""TensorBoard scalars of each test (tensorboard/ in the run directory; a resumed run purges what came after its
checkpoint)."""

from __future__ import annotations

from typing import Any

from prosthetic_grasp.experiments.training.records.hook import Hook, Run

SCALARS: tuple[str, ...] = ("test_return", "test_success", "train_return", "loss_v", "loss_q", "loss_pi", "alpha")


class TensorBoardLog(Hook):
    def __init__(self) -> None:
        self.writer: Any = None

    def started(self, trainer: Run) -> None:
        from torch.utils.tensorboard import SummaryWriter  # (slow to import: only where a run starts)

        self.writer = SummaryWriter(str(trainer.run_dir / "tensorboard"), purge_step=trainer.frames or None)

    def tested(self, trainer: Run, row: dict[str, Any]) -> None:
        if self.writer is None:
            return
        for key in SCALARS:
            self.writer.add_scalar(key, row[key], trainer.frames)
        self.writer.flush()

    def closed(self, trainer: Run) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None
