"""The robustness grid: success of a policy, and of the expert, under each perturbation family at graded levels.

Level 0 is the paper's world; levels 1-3 widen one family at a time (the others stay at the paper's
values). Every cell runs the same seeds for both policies, so their difference is not sampling luck.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

from tqdm import tqdm

from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError, ProstheticGraspEnv
from prosthetic_grasp.env.hands import load_hand
from prosthetic_grasp.env.objects import one_item
from prosthetic_grasp.env.observations import OBS_SETS
from prosthetic_grasp.env.options import MIN_JERK_ONLY, OBJECT_RANDOMIZATION, EnvOptions
from prosthetic_grasp.env.randomization import DomainRandomization
from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.plots import plt, save_figure
from prosthetic_grasp.experiments.rollout import Policy, run_episode
from prosthetic_grasp.experiments.studies.process_pool import map_in_processes
from prosthetic_grasp.expert.scripted_expert import make_expert
from prosthetic_grasp.tasks import CAMERA_FAMILIES

# family -> levels 1..3 as (label, randomization options or environment arguments).
GRID: dict[str, list[tuple[str, dict[str, Any]]]] = {
    "object_radius": [("2-3 cm", {"object_radius": (0.02, 0.03)}), ("1.5-3.5 cm", {"object_radius": (0.015, 0.035)}),
                      ("1.2-4.5 cm", {"object_radius": (0.012, 0.045)})],
    "object_height": [("18-32 cm", {"object_height": (0.18, 0.32)}), ("12-38 cm", {"object_height": (0.12, 0.38)}),
                      ("8-40 cm", {"object_height": (0.08, 0.40)})],
    "object_mass": [("0.25-1 kg", {"object_mass": (0.25, 1.0)}), ("0.1-1.5 kg", {"object_mass": (0.1, 1.5)}),
                    ("0.05-3 kg", {"object_mass": (0.05, 3.0)})],
    "object_friction": [("0.6-1", {"object_friction": (0.6, 1.0)}), ("0.35-1", {"object_friction": (0.35, 1.0)}),
                        ("0.15-1", {"object_friction": (0.15, 1.0)})],
    "object_shape": [("capsule", {"object_shapes": ("capsule",)}), ("box", {"object_shapes": ("box",)}),
                     ("sphere", {"object_shapes": ("sphere",)})],
    "start_distribution": [("r 0.2-0.6 m", {"start_radius": (0.2, 0.6), "start_angle": (math.pi / 14, math.pi / 5)}),
                           ("r 0.2-0.8 m", {"start_radius": (0.2, 0.8), "start_angle": (0.0, math.pi / 4)}),
                           ("r 0.2-1 m", {"start_radius": (0.2, 1.0), "start_angle": (-math.pi / 8, math.pi / 3)})],
    "transport_duration": [("T 5-7 s", {"transport_duration": (5.0, 7.0)}),
                           ("T 4-8 s", {"transport_duration": (4.0, 8.0)}),
                           ("T 3-9 s", {"transport_duration": (3.0, 9.0)})],
    "speed_profile": [("k 0.8-1.25", {"speed_profile": (0.8, 1.25)}), ("k 0.65-1.5", {"speed_profile": (0.65, 1.5)}),
                      ("k 0.5-2", {"speed_profile": (0.5, 2.0)})],
    "lateral_offset": [("+-2 cm", {"lateral_offset": (-0.02, 0.02)}), ("+-5 cm", {"lateral_offset": (-0.05, 0.05)}),
                       ("+-10 cm", {"lateral_offset": (-0.1, 0.1)})],
    "tremor": [("1-3 mm", {"tremor_amplitude": (0.001, 0.003)}), ("3-6 mm", {"tremor_amplitude": (0.003, 0.006)}),
               ("6-12 mm", {"tremor_amplitude": (0.006, 0.012)})],
    "obs_noise": [("sd 0.005", {"obs_noise": (0.005, 0.005)}), ("sd 0.02", {"obs_noise": (0.02, 0.02)}),
                  ("sd 0.05", {"obs_noise": (0.05, 0.05)})],
    "obs_delay": [("20 ms", {"obs_delay": (1, 1)}), ("60 ms", {"obs_delay": (3, 3)}),
                  ("120 ms", {"obs_delay": (6, 6)})],
    "actuator_strength": [("x0.7", {"actuator_strength": (0.7, 0.7)}), ("x0.5", {"actuator_strength": (0.5, 0.5)}),
                          ("x0.3", {"actuator_strength": (0.3, 0.3)})],
    "lighting": [("x0.7-1.3", {"light_intensity": (0.7, 1.3)}), ("x0.5-1.5", {"light_intensity": (0.5, 1.5)}),
                 ("x0.3-2", {"light_intensity": (0.3, 2.0)})],
    "colours": [("mild", {"object_color": (0.3, 0.9), "table_color": (0.8, 1.0)}),
                ("any object", {"object_color": (0.1, 0.9), "table_color": (0.6, 1.0)}),
                ("any", {"object_color": (0.0, 1.0), "table_color": (0.3, 1.0)})],
    "image_noise": [("sd 1 %", {"image_noise": (0.01, 0.01)}), ("sd 3 %", {"image_noise": (0.03, 0.03)}),
                    ("sd 6 %", {"image_noise": (0.06, 0.06)})],
    "camera_mount": [("1 mm, 0.02 rad", {"camera_shift": (0.001, 0.001), "camera_tilt": (0.02, 0.02)}),
                     ("3 mm, 0.05 rad", {"camera_shift": (0.003, 0.003), "camera_tilt": (0.05, 0.05)}),
                     ("6 mm, 0.1 rad", {"camera_shift": (0.006, 0.006), "camera_tilt": (0.1, 0.1)})],
    "table_pattern": [("x0.75-1.5", {"table_pattern": (6.0, 12.0)}), ("x0.5-2", {"table_pattern": (4.0, 16.0)}),
                      ("x0.25-4", {"table_pattern": (2.0, 32.0)})],
    "objects": [("cans", {"objects": "chips_can,tomato_soup_can,tuna_fish_can,master_chef_can"}),
                ("boxes, bottles, mug", {"objects": "cracker_box,sugar_box,mustard_bottle,pudding_box,gelatin_box,"
                                                    "potted_meat_can,bleach_cleanser,mug"}),
                ("all of YCB", {"objects": "ycb"})],
    "target_objects": [("cans", {"objects": "chips_can,tomato_soup_can"}),
                       ("fruit and balls", {"objects": "apple,peach,orange,plum,tennis_ball,racquetball"}),
                       ("box and mug", {"objects": "gelatin_box,mug"})],
}  # fmt: skip
"""The perturbation families of `evaluate --robustness` and their levels, mild to severe. `target_objects` draws
catalogue items (env/catalogue.py) instead of the paper's cylinder, only targets (solvability.TARGET_ITEMS: the
oracle grasps each in >= 90 % of 90 episodes), from the nearest to the cylinder to the farthest: the cans, the round
items, then the two with corners. `objects` is its predecessor (ProstheticGrasp-Robust-v1), which also drew items
this hand cannot grasp (the tuna can, 0 of 30 for the oracle): asked for by name only."""

RETIRED_FAMILIES: tuple[str, ...] = ("objects",)
"""Families kept for the tasks that name them, left out of a grid that does not ask for them by name."""

# CAMERA_FAMILIES (prosthetic_grasp/tasks.py, its one owner): the families that change only what a camera sees, in
# the grid of a palm-camera (O6) policy only.

ENV_ARGUMENTS = ("start_radius", "start_angle", "objects", "subjects")  # levels that are environment arguments


def families_for(transport: str, obs_set: str = "O0") -> list[str]:
    """The families that apply to a transport (recorded reaches bring their own start, timing and offset) and
    an observation set (the camera families need a camera)."""
    skip = {"start_distribution", *MIN_JERK_ONLY} if transport == "human" else set()
    skip |= set(RETIRED_FAMILIES)
    if obs_set in OBS_SETS:
        skip |= set(CAMERA_FAMILIES)
    return [f for f in GRID if f not in skip]


def check_families(names: Sequence[str], transport: str = "min_jerk", obs_set: str = "O0") -> list[str]:
    """The named families, or ValueError naming an unknown one."""
    allowed = families_for(transport, obs_set) + list(RETIRED_FAMILIES)
    for name in names:
        if name not in allowed:
            raise ValueError(f"unknown perturbation family {name!r} for transport {transport} and observation set "
                             f"{obs_set}; choose from {', '.join(allowed)}")  # fmt: skip
    return list(names)


Cell = tuple[str, int, str, dict[str, Any]]
"""(family, level, label, settings) of one grid cell; level 0 is the paper's world."""


def grid_cells(families: Sequence[str]) -> list[Cell]:
    """The nominal cell, then each family's levels 1..3."""
    cells: list[Cell] = [("nominal", 0, "paper", {})]
    for family in families:
        cells += [(family, level, label, kwargs) for level, (label, kwargs) in enumerate(GRID[family], start=1)]
    return cells


def cell_env(base: EnvOptions, cell: Cell) -> ProstheticGraspEnv:
    """The world of one grid cell: `base` with the cell's environment arguments and randomization."""
    kwargs = cell[3]
    env_kwargs = {k: v for k, v in kwargs.items() if k in ENV_ARGUMENTS}
    options = {k: v for k, v in kwargs.items() if k not in ENV_ARGUMENTS}
    if set(options) & set(OBJECT_RANDOMIZATION):  # a varied cylinder, also for a run trained on the catalogue
        env_kwargs["objects"] = ""
    return ProstheticGraspEnv(base, **env_kwargs, randomization=DomainRandomization(**options))


def measure_cell(
    base: EnvOptions, cell: Cell, policies: dict[str, Callable[[int], Policy]], episodes: int, seed: int
) -> list[dict[str, Any]]:
    """One row per policy: its success and mean return over the same `episodes` seeds in this cell's world."""
    family, level, label, _ = cell
    env = cell_env(base, cell)
    rows = []
    for name, make_policy in policies.items():
        policy = make_policy(env.action_space.shape[0])
        records, diverged = [], 0
        for i in range(episodes):
            try:
                records.append(run_episode(env, policy, seed + i))
            except PhysicsDivergenceError:  # counted as a failure, and reported
                diverged += 1
        successes = sum(r.success for r in records)
        rows.append({"family": family, "level": level, "label": label, "policy": name,
                     "success_rate": successes / episodes,
                     "mean_return": sum(r.episode_return for r in records) / episodes,
                     "episodes": episodes, "diverged": diverged})  # fmt: skip
    env.close()
    return rows


class SamePolicy:
    """A policy factory that hands out one given policy (picklable, for the grid's worker processes)."""

    def __init__(self, policy: Policy) -> None:
        self.policy = policy

    def __call__(self, n_actions: int) -> Policy:
        return self.policy


def expert_policy(hand: str = "ours") -> Callable[[int], Policy]:
    """A factory of the scripted expert on `hand` (its own `[expert]` values, if it declares them) for an
    environment's action count: picklable, for the grid's worker processes."""
    return partial(make_expert, "paper", hand=load_hand(hand))


def robustness_grid(
    env_options: EnvOptions,
    policies: dict[str, Callable[[int], Policy]],
    episodes: int,
    seed: int,
    families: Sequence[str] | None = None,
    progress: bool = True,
    workers: int = 1,
    cells_dir: Path | None = None,
) -> list[dict[str, Any]]:
    """Rows of (family, level, label, policy, success_rate, mean_return, episodes, diverged), in grid order.

    An episode whose physics diverges counts as a failure and is counted in `diverged`. Every cell runs the
    same seeds, so the rows do not depend on `workers`.

    Args:
        env_options: environment arguments of the run (its observation set, transport, ...).
        policies: name -> factory of a policy for an environment's action count (picklable with workers > 1:
            `SamePolicy`, `expert_policy(hand)`).
        episodes: episodes per cell and policy (seeds seed, seed + 1, ...).
        workers: cells measured at once, in spawned processes (1: here, one after another).
        cells_dir: each finished cell is written here and taken from here when the same grid runs again, so
            an interrupted grid resumes; a cell of another grid (episodes, seed, options, policies) is redone.
    """
    cells = grid_cells(list(families or families_for(env_options.transport, env_options.obs_set)))
    return measure_cells(env_options, cells, policies, episodes, seed, progress, workers, cells_dir)


def object_cells(options: EnvOptions) -> list[Cell]:
    """One cell per catalogue item of `options.objects` ("object", i, name): `evaluate --per-object`."""
    items = [item.name for item in options.catalogue()]
    if not items:
        raise ValueError("--per-object needs objects: the run's own (train --objects) or --objects ycb|NAME,...")
    return [("object", i, name, {"objects": one_item(options.objects, name)}) for i, name in enumerate(items, start=1)]


def subject_cells(options: EnvOptions) -> list[Cell]:
    """One cell per recorded subject of `options` ("subject", i, id): `evaluate --per-subject`."""
    subjects = sorted({reach.subject for reach in options.human_reaches()})
    if not subjects:
        raise ValueError("--per-subject needs recorded reaches: the run's own (train --transport human) or "
                         "--transport human, with --subjects to choose them")  # fmt: skip
    return [("subject", i, subject, {"subjects": subject}) for i, subject in enumerate(subjects, start=1)]


def measure_cells(
    env_options: EnvOptions,
    cells: Sequence[Cell],
    policies: dict[str, Callable[[int], Policy]],
    episodes: int,
    seed: int,
    progress: bool = True,
    workers: int = 1,
    cells_dir: Path | None = None,
) -> list[dict[str, Any]]:
    """`robustness_grid`'s rows for any `cells` (the grid's, or `object_cells`), resumable from `cells_dir`."""
    base = env_options.replace(randomization="")
    spec = json.loads(json.dumps({"episodes": episodes, "seed": seed, "options": base.as_dict(),
                                  "policies": sorted(policies)}))  # fmt: skip
    done: dict[int, list[dict[str, Any]]] = {}
    for i, (family, level, _, _) in enumerate(cells):
        try:
            saved = json.loads((cells_dir / f"{family}-{level}.json").read_text()) if cells_dir else {}
        except (OSError, ValueError):
            continue
        if saved.get("spec") == spec:
            done[i] = saved["rows"]
    todo = [i for i in range(len(cells)) if i not in done]
    bar = tqdm(total=len(cells), initial=len(done), desc="cells", unit="cell", disable=not progress)

    def finish(k: int, rows: list[dict[str, Any]]) -> None:
        done[todo[k]] = rows
        if cells_dir is not None:
            family, level = cells[todo[k]][:2]
            atomic_write_text(cells_dir / f"{family}-{level}.json", json.dumps({"spec": spec, "rows": rows}))
        bar.update(1)

    try:
        jobs = [(base, cells[i], policies, episodes, seed) for i in todo]
        map_in_processes(measure_cell, jobs, workers, on_done=finish)
    finally:
        bar.close()
    return [row for i in range(len(cells)) for row in done[i]]


def run_robustness(
    run_dir: Path,
    policy: Policy,
    options: EnvOptions,
    episodes: int = 30,
    seed: int = 50_000_000,
    families: str | None = None,
    workers: int = 1,
    policy_key: str = "policy",
    progress: bool = True,
) -> list[dict[str, Any]]:
    """`evaluate --robustness`: the grid for a run's `policy` and the expert, written to RUN_DIR/robustness.json
    and robustness.png. `families` is comma-separated (None: all that apply to the transport). Finished cells
    are kept in RUN_DIR/robustness_cells/<policy_key>/, so the same grid started again resumes."""
    names = [f.strip() for f in (families or "").split(",") if f.strip()]
    chosen = (check_families(names, options.transport, options.obs_set) if names
              else families_for(options.transport, options.obs_set))  # fmt: skip
    ProstheticGraspEnv(options).close()  # a bad option fails here, before any episode
    policies: dict[str, Callable[[int], Policy]] = {"trained": SamePolicy(policy),
                                                    "expert": expert_policy(options.hand)}
    cells_dir = run_dir / "robustness_cells" / policy_key
    rows = robustness_grid(options, policies, episodes, seed, chosen, progress, workers, cells_dir)
    atomic_write_text(run_dir / "robustness.json", json.dumps(rows, indent=1))
    robustness_png(rows, run_dir / "robustness.png", title=f"{run_dir.name}: success under perturbations")
    return rows


def run_per_object(
    run_dir: Path,
    policy: Policy,
    options: EnvOptions,
    episodes: int = 30,
    seed: int = 50_000_000,
    workers: int = 1,
    policy_key: str = "policy",
    progress: bool = True,
    baselines: bool = True,
) -> list[dict[str, Any]]:
    """`evaluate --per-object`: the run's `policy`, the paper's expert and the expert `"object"` on each item of
    `options.objects` (and, for a residual policy, the expert it corrects, as "NAME expert"), the same `episodes`
    seeds for every item and policy, written to RUN_DIR/objects.json. Finished items are kept in
    RUN_DIR/object_cells/<policy_key>/, so a study started again resumes. With `baselines` False the policy alone
    (in a palm camera's world the scripted policies' episodes render too, at the same cost as the policy's)."""
    scripted: dict[str, Callable[[int], Policy]] = {"expert": expert_policy(options.hand),
                                                    "object expert": partial(make_expert, "object")}
    rows = _measure_run(run_dir / "object_cells" / policy_key, policy, options, object_cells(options),
                        scripted if baselines else {}, episodes, seed, workers, progress,
                        base_expert=baselines)  # fmt: skip
    atomic_write_text(run_dir / "objects.json", json.dumps(rows, indent=1))
    return rows


def _measure_run(
    cells_dir: Path,
    policy: Policy,
    options: EnvOptions,
    cells: Sequence[Cell],
    baselines: dict[str, Callable[[int], Policy]],
    episodes: int,
    seed: int,
    workers: int,
    progress: bool = True,
    base_expert: bool = True,
) -> list[dict[str, Any]]:
    """`measure_cells` for a run's `policy` ("trained") beside `baselines` and, for a residual policy (unless
    `base_expert` is False), the expert it corrects ("NAME expert"), after a check that `options` build (before
    any episode)."""
    ProstheticGraspEnv(options).close()
    policies: dict[str, Callable[[int], Policy]] = {"trained": SamePolicy(policy), **baselines}
    residual = base_expert and getattr(policy, "residual", False)
    base = getattr(policy, "config", {}).get("expert", "paper") if residual else None
    if base is not None and f"{base} expert" not in policies:
        policies[f"{base} expert"] = partial(make_expert, base, hand=load_hand(options.hand))
    return measure_cells(options, cells, policies, episodes, seed, progress, workers, cells_dir)


def run_per_subject(
    run_dir: Path,
    policy: Policy,
    options: EnvOptions,
    episodes: int = 30,
    seed: int = 50_000_000,
    workers: int = 1,
    policy_key: str = "policy",
) -> list[dict[str, Any]]:
    """`evaluate --per-subject`: the run's `policy` and the best fixed closing rule (the `reach` expert; for a
    residual policy also the expert it corrects) on each recorded subject of `options`, the same `episodes`
    seeds for every subject and policy, each rate with its 95 % Wilson interval, written to
    RUN_DIR/subjects.json. Finished subjects are kept in RUN_DIR/subject_cells/<policy_key>/ (resumable)."""
    from prosthetic_grasp.experiments.studies.sweep_statistics import wilson_interval

    rows = _measure_run(run_dir / "subject_cells" / policy_key, policy, options, subject_cells(options),
                        {"reach expert": partial(make_expert, "reach")}, episodes, seed, workers)  # fmt: skip
    for row in rows:
        row["ci95"] = list(wilson_interval(round(row["success_rate"] * row["episodes"]), row["episodes"]))
    atomic_write_text(run_dir / "subjects.json", json.dumps(rows, indent=1))
    return rows


def robustness_table(rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table: one row per family and level, one column per policy."""
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    cells: dict[tuple[str, int], dict[str, Any]] = {}
    for r in rows:
        text = f"{r['success_rate']:.0%}" + (f" [{r['ci95'][0]:.0%}, {r['ci95'][1]:.0%}]" if "ci95" in r else "")
        text += f" ({r['diverged']} diverged)" if r.get("diverged") else ""
        cells.setdefault((r["family"], r["level"]), {"label": r["label"]})[r["policy"]] = text
    lines = ["| family | level | " + " | ".join(f"{p} success" for p in policies) + " |",
             "|---|---|" + "---|" * len(policies)]  # fmt: skip
    for (family, _level), cell in cells.items():
        lines.append(f"| {family} | {cell['label']} | " + " | ".join(cell[p] for p in policies) + " |")
    return "\n".join(lines)


def robustness_png(rows: Sequence[dict[str, Any]], path: Path, title: str = "") -> None:
    """Small multiples: success against level for each family, one line per policy."""
    nominal = {r["policy"]: r["success_rate"] for r in rows if r["family"] == "nominal"}
    families = [f for f in dict.fromkeys(r["family"] for r in rows) if f != "nominal"]
    policies = list(nominal)
    cols = 4
    n_rows = max(1, math.ceil(len(families) / cols))
    fig, axes = plt.subplots(n_rows, cols, figsize=(3.0 * cols, 2.3 * n_rows), squeeze=False, sharey=True)
    for ax, family in zip(axes.flat, families):
        chosen = [r for r in rows if r["family"] == family]
        labels = ["paper"] + [r["label"] for r in chosen if r["policy"] == policies[0]]
        for style, p in zip(("-o", "--s", ":^"), policies):
            ys = [nominal[p]] + [r["success_rate"] for r in chosen if r["policy"] == p]
            ax.plot(range(len(ys)), [100 * y for y in ys], style, ms=4, label=p)
        ax.set_xticks(range(len(labels)), labels, fontsize=6, rotation=20)
        ax.set_title(family, fontsize=9)
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(families) :]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("success (%)", fontsize=8)
    axes.flat[0].legend(fontsize=7, loc="lower left")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
