"""The one place that wires the environment, the expert and the agent, in four parts and a shared base.

- `rollout`, `plots`, `atomic_files` (shared): the episode loop, videos and frames; figures; atomic writes.
  They import only `env` and `expert`.
- `datasets/`: expert demonstrations as Minari datasets. Imports the shared base, `env` and `expert`.
- `training/`: the training config, the trainer (Algorithm 1), checkpoints and a run's trained policy.
  Imports `agent`, `env`, `expert`, `datasets` and the shared base.
- `studies/`: seed sweeps of the paper's figures (local pool or Ray), their statistics, the robustness grid, and
  the benchmark's scorer. Imports `training` and everything below it, and `runtime` (the scorer runs exported
  controllers).
- `deployment/`: export of a trained policy for `prosthetic_grasp.runtime` (ONNX, TorchScript).
  Imports `training`, `runtime` and the shared base.

No part imports one listed after it except as stated; `tests/test_architecture.py` checks these rules.
"""
