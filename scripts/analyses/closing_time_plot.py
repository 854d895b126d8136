"""The closing-time map (scripts/analyses/closing_time_map.sh) as a table and a figure: the `reach` rule's
success on all 512 recorded reaches against the fingers' closing time, for each user model and carry, with 95 %
Wilson intervals.

    python scripts/analyses/closing_time_plot.py [--data docs/data/closing-time-map] \
        [--png docs/img/closing_time_map.png]

Prints the Markdown table (also written to DATA/table.md) and writes the figure.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.plots import save_figure
from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval

CLOSING_TIMES = ("1.57", "1.0", "0.8", "0.5", "0.37")  # (s) as the map's file names write them
USERS = ("replay", "waits", "hurried")
CARRIES = ("rigid", "compliant")


def read_cells(data: Path) -> dict[tuple[str, str, str], tuple[float, float, float]]:
    """(carry, user, closing time) -> (rate, low, high) for every cell written."""
    cells = {}
    for carry in CARRIES:
        for user in USERS:
            for ct in CLOSING_TIMES:
                suffix = "" if user == "replay" else f"_{user}"
                path = data / f"reach-expert_{carry}_ct{ct}{suffix}.json"
                if path.is_file() and path.stat().st_size:
                    row = json.loads(path.read_text())
                    n = int(row["episodes"])
                    successes = round(row["success_rate"] * n)
                    cells[(carry, user, ct)] = (successes / n, *wilson_interval(successes, n))
    return cells


def table(cells: dict) -> str:
    head = "| carry | user | " + " | ".join(f"{ct} s" for ct in CLOSING_TIMES) + " |"
    lines = [head, "|---|---|" + "---|" * len(CLOSING_TIMES)]
    for carry in CARRIES:
        for user in USERS:
            shown = []
            for ct in CLOSING_TIMES:
                cell = cells.get((carry, user, ct))
                shown.append(f"{100 * cell[0]:.0f} % [{100 * cell[1]:.0f}, {100 * cell[2]:.0f}]" if cell else "")
            lines.append(f"| {carry} | {user} | " + " | ".join(shown) + " |")
    return "\n".join(lines) + "\n"


def figure(cells: dict, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, carry in zip(axes, CARRIES, strict=True):
        for user, style in zip(USERS, ("o-", "s--", "^:"), strict=True):
            points = [(float(ct), *cells[(carry, user, ct)]) for ct in CLOSING_TIMES if (carry, user, ct) in cells]
            if not points:
                continue
            ct, rate, low, high = (list(v) for v in zip(*points, strict=True))
            ax.errorbar(ct, [100 * r for r in rate], yerr=[[100 * (r - lo) for r, lo in zip(rate, low, strict=True)],
                        [100 * (hi - r) for r, hi in zip(rate, high, strict=True)]], fmt=style, capsize=3,
                        label=f"user {user}")  # fmt: skip
        for at, name in ((0.37, "Michelangelo"), (0.8, "i-limb Q., Vincent"), (1.57, "paper hand")):
            ax.axvline(at, color="0.85", lw=0.8, zorder=0)
            ax.text(at, 2, name, rotation=90, fontsize=7, color="0.4", ha="right", va="bottom")
        ax.set_title(f"{carry} carry")
        ax.set_xlabel("full closing time of the fingers (s)")
        ax.set_ylim(0, 100)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("grasp success, 512 recorded reaches (%)")
    axes[1].legend(loc="lower right")
    fig.suptitle("The fixed `reach` rule against finger speed, user and carry (95 % Wilson intervals)")
    fig.tight_layout()
    save_figure(fig, png)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", default="docs/data/closing-time-map")
    parser.add_argument("--png", default="docs/img/closing_time_map.png")
    args = parser.parse_args()
    cells = read_cells(Path(args.data))
    text = table(cells)
    atomic_write_text(Path(args.data) / "table.md", text)
    print(text, end="")
    figure(cells, Path(args.png))
    print(f"wrote {args.png} and {Path(args.data) / 'table.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
