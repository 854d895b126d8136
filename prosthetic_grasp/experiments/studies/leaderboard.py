"""A leaderboard from benchmark score cards (`prosthetic-grasp leaderboard CARD_DIR... --out docs/leaderboard.md`).

One table per task, the controllers by success, each with its 95 % interval, its success on solvable reaches
(reach tasks), on held-out items or subjects where the card has them, and its failures; then the task's oracle
bound, and on the real-reach task the authors' published figure with its conditions. Nothing is typed by hand:
the page is written from the cards, and tests/test_leaderboard.py checks that docs/leaderboard.md is what this
module writes from docs/data/benchmark/.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.studies.score_card import percent
from prosthetic_grasp.tasks import TASKS

PUBLISHED: dict[str, tuple[str, str]] = {
    "ProstheticGrasp-Reach-v1": (
        "75 %",
        "the authors' follow-up (DEXTRON), best reported: their own hand model, their time scaling (recorded time "
        "x 2.5 + 0.5 s + noise) and success counted only on settings some member of their scripted family solves; "
        "compare with this table's 'on solvable reaches' column",
    ),
}
"""Published figures shown beside a task's table, with the conditions under which they were measured."""


class LeaderboardError(ValueError):
    """A card folder that cannot be read, in one line."""


def read_cards(folders: list[Path]) -> list[dict[str, Any]]:
    """The score cards of `folders`: each a folder written by `benchmark`, or a folder of such folders (every
    subfolder with a score_card.json, in name order)."""
    cards = []
    for folder in folders:
        path = folder / "score_card.json"
        inside = sorted(p / "score_card.json" for p in folder.iterdir() if (p / "score_card.json").is_file()) \
            if folder.is_dir() and not path.is_file() else []  # fmt: skip
        if not path.is_file() and not inside:
            raise LeaderboardError(f"{folder}: no score_card.json in it or its subfolders; write one with "
                                   "'prosthetic-grasp benchmark'")  # fmt: skip
        cards += [json.loads(p.read_text()) for p in ([path] if path.is_file() else inside)]
    return cards


def leaderboard_markdown(cards: list[dict[str, Any]]) -> str:
    """The page: a table per task (in the registry's order) of every card that scored it."""
    versions = sorted({c["package_version"] for c in cards})
    lines = ["# Leaderboard", "",
             "Written by `prosthetic-grasp leaderboard docs/data/benchmark --out docs/leaderboard.md` from the "
             "score cards of `prosthetic-grasp benchmark` ([how to score a controller](benchmark.md), "
             f"[the tasks](tasks.md)); do not edit it by hand. Package version(s) of the cards: {', '.join(versions)}. "
             "95 % Wilson intervals.", ""]  # fmt: skip
    lines += _overview(cards)
    for task_id, t in TASKS.items():
        entries = [(c, e) for c in cards for e in c["tasks"] if e["task"] == task_id]
        if not entries:
            continue
        entries.sort(key=lambda ce: -ce[1]["rate"])
        reach = t.split == "subjects"
        lines += [f"## {task_id}", "", f"{t.summary[0].upper()}{t.summary[1:]}.", ""]
        head = ["controller", "kind", "success", "episodes"] + (["on solvable reaches"] if reach else []) + [
            "held out", "knocked over / never lifted / dropped"]  # fmt: skip
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for card, e in entries:
            f = e["failures"]
            held = percent(e.get("held_out")) or ("all" if any(u["held_out"] for u in e["units"].values()) else "-")
            row = [card.get("label", card["controller"]), card["kind"], percent(e), str(e["n"])]
            row += [percent(e.get("solvable"))] if reach else []
            row += [held, f"{f['knocked over']} / {f['never lifted']} / {f['lifted, then dropped']}"]
            lines.append("| " + " | ".join(row) + " |")
        oracle = next((e["oracle"] for _, e in entries if e.get("oracle")), None)
        if oracle:
            lines += ["", "Oracle bound (on each episode the best of the 48 scripted variants, from the table shipped "
                      f"with the task): {percent(oracle, bounds=False)}."]  # fmt: skip
        if task_id in PUBLISHED:
            figure, conditions = PUBLISHED[task_id]
            lines += ["", f"Published: **{figure}**, {conditions}."]
        lines.append("")
    return "\n".join(lines)


def _overview(cards: list[dict[str, Any]]) -> list[str]:
    """Success of each controller on each task it was scored on, and what each controller is."""
    scored = [t for t in TASKS if any(e["task"] == t for c in cards for e in c["tasks"])]
    short = [t.removeprefix("ProstheticGrasp-") for t in scored]
    lines = ["| controller | " + " | ".join(short) + " |", "|---|" + "---|" * len(scored)]
    cards = sorted(cards, key=lambda c: c.get("label", c["controller"]))
    for c in cards:
        rates = {e["task"]: percent(e, bounds=False) for e in c["tasks"]}
        lines.append(f"| {c.get('label', c['controller'])} | " + " | ".join(rates.get(t, "") for t in scored) + " |")
    lines += ["", "The controllers:", ""]
    lines += [f"- **{c.get('label', c['controller'])}** ({c['kind']}): {c.get('note') or c['controller']}"
              for c in cards]  # fmt: skip
    return lines + [""]


def write_leaderboard(folders: list[Path], out: Path) -> int:
    """Write the page from the cards of `folders`; returns how many cards it holds."""
    cards = read_cards(folders)
    atomic_write_text(out, leaderboard_markdown(cards))
    return len(cards)
