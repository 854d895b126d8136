"""Target items: the oracle's rate per item over pooled object tables, and the grid's cells that draw them."""

from __future__ import annotations

from pathlib import Path

from prosthetic_grasp.env.catalogue import YCB_ITEMS
from prosthetic_grasp.experiments.studies.robustness import GRID, check_families, families_for
from prosthetic_grasp.experiments.studies.solvability import TARGET_ITEMS, item_targets, read_table
from prosthetic_grasp.tasks import TASKS

OBJECTS = Path(__file__).parent.parent / "docs" / "data" / "objects"
TABLES = ("solvable_objects.csv", "solvable_round_unturned.csv", "solvable_objects_seed80000000.csv",
          "solvable_mustard_bottle_seed80000000.csv", "solvable_targets_seed80000000.csv")  # fmt: skip
"""The tables behind TARGET_ITEMS, in the order scripts/analyses/object_targets.py pools them."""


def _row(item: str, seed: int, solvable: bool) -> dict[str, object]:
    return {"object": item, "seed": seed, "solvable": str(solvable)}


def test_an_item_is_a_target_only_at_90_percent_of_at_least_90_episodes():
    sure = [_row("a", s, True) for s in range(89)]
    just = [_row("b", s, s >= 9) for s in range(90)]  # 81 of 90
    short = [_row("c", s, s >= 10) for s in range(90)]  # 80 of 90
    targets = item_targets([sure + just + short])
    assert [k for k, t in targets.items() if t["target"]] == ["b"]
    assert targets["a"]["episodes"] == 89 and targets["b"]["oracle_successes"] == 81


def test_a_later_table_replaces_the_same_episode_of_an_earlier():
    first = [_row("a", s, False) for s in range(90)]
    again = [_row("a", s, True) for s in range(90)]
    assert item_targets([first, again])["a"]["target"] and not item_targets([again, first])["a"]["target"]


def test_the_target_items_are_what_the_committed_tables_say():
    targets = item_targets([read_table(OBJECTS / name) for name in TABLES])
    assert tuple(k for k, t in targets.items() if t["target"]) == TARGET_ITEMS
    assert min(targets[k]["episodes"] for k in TARGET_ITEMS) >= 90


def test_the_grid_draws_only_targets_and_keeps_the_old_cells_for_robust_v1():
    drawn = {name for _, kwargs in GRID["target_objects"] for name in kwargs["objects"].split(",")}
    assert drawn == set(TARGET_ITEMS) - {"paper_cylinder"} and drawn <= set(YCB_ITEMS)
    assert "target_objects" in families_for("min_jerk") and "objects" not in families_for("min_jerk")
    assert check_families(["objects"]) == ["objects"]  # still there by name, for the tasks that name it
    assert "objects" in TASKS["ProstheticGrasp-Robust-v1"].families
    v2 = TASKS["ProstheticGrasp-Robust-v2"].families
    assert "target_objects" in v2 and "objects" not in v2
