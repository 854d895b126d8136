"""A benchmark's score card: one task's rates from its units' episodes (`task_card`), and the card as Markdown.

Each rate carries its 95 % Wilson interval; a reach task's card also gives the per-reach oracle bound and the
success on solvable reaches, from the oracle table shipped with the task (env/assets/oracle/).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from prosthetic_grasp.experiments.rollout import OUTCOMES
from prosthetic_grasp.experiments.studies.solvability import read_table
from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval
from prosthetic_grasp.tasks import Task

ORACLE_DIR = Path(__file__).resolve().parents[2] / "env" / "assets" / "oracle"


def _rate(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    k, n = sum(int(r["success"]) for r in rows), len(rows)
    return {"successes": k, "n": n, "rate": k / n if n else float("nan"), "ci95": list(wilson_interval(k, n))}


def _oracle(t: Task, rows: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    if not t.oracle:
        return None
    table = {r["reach"]: r for r in read_table(ORACLE_DIR / t.oracle)}
    solvable = [{"success": int(table[r["episode"]]["solvable"])} for r in rows]
    return _rate(solvable)


def _solvable(t: Task, rows: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """Success on the reaches some scripted variant grasps (the terms of the authors' follow-up's 75 %)."""
    if not t.oracle:
        return None
    table = {r["reach"]: r for r in read_table(ORACLE_DIR / t.oracle)}
    return _rate([r for r in rows if table[r["episode"]]["solvable"]])


def task_card(t: Task, rows: Sequence[dict[str, Any]], trained_on: set[str] | None = None) -> dict[str, Any]:
    """One task's part of the score card; `trained_on`: the units the controller trained on (None: unknown).

    A unit is held out when the task holds it out (the YCB task's items) or, on a task split by subject, when the
    controller did not train on it; `held_out` and `trained_on` pool each kind where the card has both."""
    by_unit: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by_unit.setdefault(str(r["unit"]), []).append(r)
    outcomes = Counter(r["outcome"] for r in rows)
    card: dict[str, Any] = {
        "task": t.id, "version": t.version, "summary": t.summary, "interval": t.interval, **_rate(rows),
        "failures": {o: outcomes.get(o, 0) for o in OUTCOMES[1:]},
        "units": {u: {**_rate(rs), "held_out": _held_out(t, u, trained_on)} for u, rs in by_unit.items()},
        "oracle": _oracle(t, rows),
        "solvable": _solvable(t, rows),
        "trained_on_units": None if trained_on is None else sorted(trained_on & set(by_unit)),
    }  # fmt: skip
    held = {u for u in by_unit if card["units"][u]["held_out"]}
    if held and held != set(by_unit):
        card["held_out"] = _rate([r for r in rows if r["unit"] in held])
        card["trained_on"] = _rate([r for r in rows if r["unit"] not in held])
    return card


def _held_out(t: Task, unit: str, trained_on: set[str] | None) -> bool:
    if t.split == "objects":
        return unit in t.held_out and (trained_on is None or unit not in trained_on)
    return t.split == "subjects" and trained_on is not None and unit not in trained_on


def _pct(entry: dict[str, Any]) -> str:
    lo, hi = entry["ci95"]
    return f"{100 * entry['rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] ({entry['successes']}/{entry['n']})"


def card_markdown(card: dict[str, Any]) -> str:
    interval = card["tasks"][0]["interval"] if card["tasks"] else ""
    lines = [f"# Score card: {card['label']} ({card['kind']}: {card['controller']})", "",
             f"prosthetic-grasp {card['package_version']}; {interval}", "",
             "| task | success | oracle bound | knocked over / never lifted / dropped |",
             "|---|---|---|---|"]  # fmt: skip
    for c in card["tasks"]:
        f = c["failures"]
        oracle = _pct(c["oracle"]) if c["oracle"] else "-"
        lines.append(f"| {c['task']} | {_pct(c)} | {oracle} | "
                     f"{f['knocked over']} / {f['never lifted']} / {f['lifted, then dropped']} |")  # fmt: skip
    for c in card["tasks"]:
        lines += ["", f"## {c['task']}: {c['summary']}", "", "| unit | success |", "|---|---|"]
        lines += [f"| {u}{' (held out)' if e['held_out'] else ''} | {_pct(e)} |" for u, e in c["units"].items()]
        if "held_out" in c:
            lines += ["", f"Held out: {_pct(c['held_out'])}; trained on: {_pct(c['trained_on'])}."]
        if c["trained_on_units"]:
            lines += ["", f"The controller trained on {', '.join(c['trained_on_units'])}: those rows are not a "
                      "held-out score."]  # fmt: skip
    for name, why in card["not_applicable"].items():
        lines += ["", f"{name}: not scored ({why})."]
    return "\n".join(lines) + "\n"
