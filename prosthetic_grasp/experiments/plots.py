"""Figures: the learning curve of a run."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from prosthetic_grasp.experiments.checkpoint import atomic_write_bytes  # noqa: E402

MAX_RETURN = 43  # the paper's largest episode return


def save_figure(fig: plt.Figure, path: Path, dpi: int = 110) -> None:
    """Write a figure as PNG atomically and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(Path(path), buf.getvalue())


def learning_curve_png(rows: Sequence[dict[str, Any]], path: Path, title: str = "") -> None:
    """Test return and success rate against agent episodes."""
    episodes = [r["agent_episodes"] for r in rows]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(episodes, [r["test_return"] for r in rows], marker="o", ms=3, label="test return (mean action)")
    ax.plot(episodes, [r["train_return"] for r in rows], alpha=0.6, label="training return (last 10)")
    ax.axhline(MAX_RETURN, color="grey", ls=":", lw=1, label="maximum (43)")
    ax.set_xlabel("agent episodes")
    ax.set_ylabel("sum of rewards per episode")
    ax.set_ylim(-1, 46)
    ax2 = ax.twinx()
    ax2.plot(episodes, [100 * r["test_success"] for r in rows], color="tab:green", alpha=0.5, ls="--",
             label="test success (%)")  # fmt: skip
    ax2.set_ylim(-2.5, 115)
    ax2.set_ylabel("test success (%)")
    lines = ax.get_legend_handles_labels()[0] + ax2.get_legend_handles_labels()[0]
    ax.legend(lines, [ln.get_label() for ln in lines], loc="upper left", fontsize=8)
    ax.set_title(title, fontsize=9)
    save_figure(fig, path)
