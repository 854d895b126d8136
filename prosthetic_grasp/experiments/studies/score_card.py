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


def solvable_flags(t: Task, rows: Sequence[dict[str, Any]]) -> list[bool] | None:
    """Per scored episode, whether some scripted variant grasps it (the task's shipped oracle table: by recording
    for the reach tasks, by item and seed for the YCB task); None where the task has no table."""
    if not t.oracle:
        return None
    table = read_table(ORACLE_DIR / t.oracle)
    if t.split == "objects":
        by_episode = {(r["object"], int(r["seed"])): r["solvable"] for r in table}
        return [by_episode[(str(r["unit"]), int(r["seed"]))] for r in rows]
    by_reach = {r["reach"]: r["solvable"] for r in table}
    return [by_reach[str(r["episode"])] for r in rows]


def _oracle(flags: list[bool] | None) -> dict[str, Any] | None:
    return None if flags is None else _rate([{"success": int(f)} for f in flags])


def _solvable(rows: Sequence[dict[str, Any]], flags: list[bool] | None) -> dict[str, Any] | None:
    """Success on the episodes some scripted variant grasps (the terms of the authors' follow-up's 75 %)."""
    return None if flags is None else _rate([r for r, f in zip(rows, flags) if f])


def task_card(t: Task, rows: Sequence[dict[str, Any]], trained_on: set[str] | None = None) -> dict[str, Any]:
    """One task's part of the score card; `trained_on`: the units the controller trained on (None: unknown).

    A unit is held out when the task holds it out (the YCB task's items) or, on a task split by subject, when the
    controller did not train on it; `held_out` and `trained_on` pool each kind where the card has both."""
    flags = solvable_flags(t, rows)
    by_unit: dict[str, list[dict[str, Any]]] = {}
    oracle_by_unit: dict[str, list[bool]] = {}
    for i, r in enumerate(rows):
        by_unit.setdefault(str(r["unit"]), []).append(r)
        if flags is not None:
            oracle_by_unit.setdefault(str(r["unit"]), []).append(flags[i])
    outcomes = Counter(r["outcome"] for r in rows)
    card: dict[str, Any] = {
        "task": t.id, "version": t.version, "summary": t.summary, "interval": t.interval, **_rate(rows),
        "failures": {o: outcomes.get(o, 0) for o in OUTCOMES[1:]},
        "units": {u: {**_rate(rs), "held_out": _held_out(t, u, trained_on),
                      "oracle": _oracle(oracle_by_unit.get(u))} for u, rs in by_unit.items()},
        "oracle": _oracle(flags),
        "solvable": _solvable(rows, flags),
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


def percent(entry: dict[str, Any] | None, bounds: bool = True, counts: bool = False) -> str:
    """A rate of the card as text: "93.8 %", with its 95 % interval and its successes/episodes if asked; empty for
    no rate."""
    if not entry or not entry["n"]:
        return ""
    lo, hi = entry["ci95"]
    text = f"{100 * entry['rate']:.1f} %" + (f" [{100 * lo:.1f}, {100 * hi:.1f}]" if bounds else "")
    return text + (f" ({entry['successes']}/{entry['n']})" if counts else "")


def _pct(entry: dict[str, Any]) -> str:
    return percent(entry, counts=True)


def card_markdown(card: dict[str, Any]) -> str:
    interval = card["tasks"][0]["interval"] if card["tasks"] else ""
    policy = f", its {card['checkpoint']} policy" if card.get("checkpoint", "final") != "final" else ""
    lines = [f"# Score card: {card['label']} ({card['kind']}: {card['controller']}{policy})", "",
             f"prosthetic-grasp {card['package_version']}; {interval}", "",
             "| task | success | oracle bound | knocked over / never lifted / dropped |",
             "|---|---|---|---|"]  # fmt: skip
    for c in card["tasks"]:
        f = c["failures"]
        oracle = _pct(c["oracle"]) if c["oracle"] else "-"
        lines.append(f"| {c['task']} | {_pct(c)} | {oracle} | "
                     f"{f['knocked over']} / {f['never lifted']} / {f['lifted, then dropped']} |")  # fmt: skip
    for c in card["tasks"]:
        lines += ["", f"## {c['task']}: {c['summary']}", "", "| unit | success | oracle bound |", "|---|---|---|"]
        lines += [f"| {u}{' (held out)' if e['held_out'] else ''} | {_pct(e)} | "
                  f"{_pct(e['oracle']) if e.get('oracle') else '-'} |" for u, e in c["units"].items()]  # fmt: skip
        if "held_out" in c:
            lines += ["", f"Held out: {_pct(c['held_out'])}; trained on: {_pct(c['trained_on'])}."]
        if c["trained_on_units"]:
            lines += ["", f"The controller trained on {', '.join(c['trained_on_units'])}: those rows are not a "
                      "held-out score."]  # fmt: skip
    for name, why in card["not_applicable"].items():
        lines += ["", f"{name}: not scored ({why})."]
    return "\n".join(lines) + "\n"
