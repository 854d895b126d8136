"""Figures: the learning curve of a run, the state space, picture tiles."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from prosthetic_grasp.experiments.atomic_files import atomic_write_bytes  # noqa: E402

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
    ax.legend(lines, [str(ln.get_label()) for ln in lines], loc="lower right", fontsize=8)
    ax.set_title(title, fontsize=9)
    save_figure(fig, path)


def distill_curve_png(rows: Sequence[dict[str, Any]], path: Path, title: str = "") -> None:
    """A student's test success after each DAgger iteration, against its teacher's on the same episodes."""
    frames = [r["frames"] / 1000 for r in rows]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(frames, [100 * r["test_success"] for r in rows], marker="o", ms=3, label="student (palm camera, O6)")
    ax.axhline(100 * rows[-1]["teacher_test_success"], color="grey", ls=":", lw=1, label="teacher (state)")
    ax.set_xlabel("frames gathered (thousands)")
    ax.set_ylabel("test success (%)")
    ax.set_ylim(-2.5, 105)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title, fontsize=9)
    save_figure(fig, path)


def state_space_png(groups: dict[str, list], path: Path, title: str = "") -> None:
    """Closure h against normalized distance d for each episode (the paper's Fig. 3).

    Args:
        groups: label -> EpisodeRecords; successes are drawn solid, failures dashed.
    """
    fig, ax = plt.subplots(figsize=(5.6, 4.2))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for (label, episodes), color in zip(groups.items(), colors):
        for outcome, style in ((True, "-"), (False, "--")):
            chosen = [e for e in episodes if e.success == outcome]
            for i, e in enumerate(chosen):
                name = f"{label}, {'success' if outcome else 'failure'} ({len(chosen)})" if i == 0 else None
                ax.plot(e.normalized_distance, e.closure, style, color=color, alpha=0.6, lw=1, label=name)
    ax.invert_xaxis()
    ax.set_xlabel("normalized hand-object distance d (time runs to the right)")
    ax.set_ylabel("hand closure h (0 open, 1 closed)")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    save_figure(fig, path)


def tiles_png(tiles: Sequence[tuple[np.ndarray | None, str]], path: Path, title: str = "", columns: int = 5) -> None:
    """Pictures in a grid, each with its caption; None is a blank tile."""
    shape = next((image.shape for image, _ in tiles if image is not None), (300, 400, 3))
    n_rows = max(1, -(-len(tiles) // columns))
    fig, axes = plt.subplots(n_rows, columns, figsize=(3.2 * columns, 2.7 * n_rows), squeeze=False)
    for ax, (image, caption) in zip(axes.flat, tiles):
        ax.imshow(image if image is not None else np.full(shape, 255, np.uint8))
        ax.set_title(caption, fontsize=9)
    for ax in axes.flat:
        ax.axis("off")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    save_figure(fig, path, dpi=70)
