"""The distillation's settings (`prosthetic-grasp distill`): declared apart from the distiller, so the command line
builds its flags without importing PyTorch."""

from __future__ import annotations

import math
from dataclasses import dataclass

from prosthetic_grasp.env.settings import check_settings, option


@dataclass(frozen=True)
class DistillConfig:
    """How the student is distilled (the environment's options are the student's world, `EnvOptions`)."""

    iterations: int = option(8, "DAgger iterations (the first gathers the teacher's own episodes)", positive=True)
    episodes: int = option(20, "episodes gathered per iteration", positive=True)
    gradient_steps: int = option(500, "student updates after each iteration's gathering", positive=True)
    batch_size: int = option(128, "samples per update", positive=True)
    lr: float = option(1e-3, "Adam learning rate", positive=True, bounds=(0, 1), below_high=True)
    augment: bool = option(True, "random-shift the images of every batch by up to 4 px")
    test_episodes: int = option(20, "test episodes of the student after each iteration (the same every time)",
                                bounds=(0, math.inf))  # fmt: skip
    seed: int = option(0, "seed of the student's initialization, batches and episodes", bounds=(0, math.inf))
    torch_threads: int = option(2, "threads for the student's updates", positive=True)

    def check(self) -> None:
        """ValueError (settings.SettingError) naming the first setting that cannot work."""
        check_settings(self)
