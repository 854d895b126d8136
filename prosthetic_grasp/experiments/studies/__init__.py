"""Studies over many runs: seed sweeps of the paper's figures, their statistics, and the robustness grid."""
