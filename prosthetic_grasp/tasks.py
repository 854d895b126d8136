"""Named, versioned benchmark tasks: each fixes a world, its training and held-out split, and how it is scored.

Every task is a Gymnasium id registered when the package is imported (`gym.make("ProstheticGrasp-Paper-v1")`);
this module imports nothing of the environment until a task's options are built, so the import stays light (the
runtime, `prosthetic_grasp.runtime`, imports the package).
A task's definition never changes once released: a change is a new version, and the old one stays registered.
`tests/data/tasks.json` pins every option value of every task, so a change to an environment default that
would move a released task fails the tests instead of passing silently.

Version history:
- v1 (2026-12-24, package 0.4.0): Paper, Reach, Prosthesis, YCB, Robust, Robust-Camera, Paper-Camera,
  Prosthesis-Camera.
- v2 of Robust (2026-12-24): the catalogue cells draw only target items (`target_objects`); Robust-v1 stays.
- ProstheticGrasp-v0 (since 0.1) is the paper's world with any keyword on top; it stays registered as it was.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from prosthetic_grasp.env.options import EnvOptions

ENTRY_POINT = "prosthetic_grasp.env.grasp_env:ProstheticGraspEnv"
REACH_SEED = 70_000_000
"""A reach task's recording i (in the order of the shipped recordings) is tried once, at the grasp point of seed
REACH_SEED + i: the seeds of `prosthetic-grasp solvable`, so a score lines up reach by reach with the oracle."""


@dataclass(frozen=True)
class Task:
    """A world, its split and its evaluation protocol.

    options: the EnvOptions that differ from the defaults (tests/data/tasks.json pins all of them).
    split: "" (one world, no held-out part), "subjects" (leave one subject out: every subject is held out by
        one fold, and each is scored on its own), "objects" (train on `train`, score every item; `held_out`
        are the items a policy must not have trained on) or "cells" (the robustness grid: the paper's world and
        each of `families` at levels 1-3, scored cell by cell; the cells' settings are
        experiments/studies/robustness.py's GRID, pinned with the task by tests/data/tasks.json).
    episodes: per group (the world's seeds in chunks, or per item); a reach task tries every reach once.
    seed: the first episode's seed (REACH_SEED for the reach tasks).
    oracle: the package asset (env/assets/oracle/) of the oracle table, per reach or per item and seed, where the
        task has one.
    """

    id: str
    summary: str
    options: dict[str, Any] = field(default_factory=dict)
    split: str = ""
    train: tuple[str, ...] = ()
    held_out: tuple[str, ...] = ()
    episodes: int = 100
    seed: int = 90_000_000
    interval: str = "Wilson score, 95 %"
    oracle: str = ""
    families: tuple[str, ...] = ()

    @property
    def version(self) -> int:
        return int(self.id.rsplit("-v", 1)[1])

    def env_options(self) -> EnvOptions:
        from prosthetic_grasp.env.options import EnvOptions

        return EnvOptions(**self.options)


YCB_HELD_OUT: tuple[str, ...] = ("tomato_soup_can", "pudding_box", "potted_meat_can", "orange", "mug", "racquetball")
"""Items of the YCB task that a policy does not train on: one of each kind with a sibling in the training part
(a can, two boxes, a fruit, the mug, a ball)."""

YCB_TRAIN: tuple[str, ...] = (
    "chips_can", "master_chef_can", "cracker_box", "sugar_box", "mustard_bottle", "tuna_fish_can", "gelatin_box",
    "banana", "apple", "lemon", "peach", "plum", "bleach_cleanser", "tennis_ball",
)  # fmt: skip
"""The YCB items the YCB task trains on (with YCB_HELD_OUT, the 20 of env/objects.py)."""

ROBUST_FAMILIES: tuple[str, ...] = (
    "object_radius", "object_height", "object_mass", "object_friction", "object_shape", "start_distribution",
    "transport_duration", "speed_profile", "lateral_offset", "tremor", "obs_noise", "obs_delay", "actuator_strength",
    "objects",
)  # fmt: skip
"""The robustness grid's families of ProstheticGrasp-Robust-v1: those that change the world a state policy acts in
(not the camera's image)."""

ROBUST_FAMILIES_V2: tuple[str, ...] = (*ROBUST_FAMILIES[:-1], "target_objects")
"""ProstheticGrasp-Robust-v2's: v1's with its catalogue cells drawing only target items (`target_objects`)."""

CAMERA_FAMILIES: tuple[str, ...] = ("lighting", "colours", "image_noise", "camera_mount", "table_pattern")
"""The robustness grid's families that change only the palm camera's image."""

# The prosthesis world of 2026-12-24 (WORLDS["prosthesis"] in env/options.py), written out: a task keeps its values
# when the named world moves on.
_PROSTHESIS = {"transport": "human", "closing_time": 0.8, "obs_extra": "touch", "user": "waits", "carry": "compliant"}
TASKS: dict[str, Task] = {t.id: t for t in (
    Task("ProstheticGrasp-Paper-v1", "the paper's world: minimum-jerk reaches to the cylinder, 100 episodes"),
    Task("ProstheticGrasp-Reach-v1", "the 512 recorded reaches of 8 people (rigid carry, the paper's hand and "
         "fingers), leave one subject out, every reach once", {"transport": "human"}, split="subjects",
         seed=REACH_SEED, oracle="reach-v1.csv"),  # fmt: skip
    Task("ProstheticGrasp-Prosthesis-v1", "the recorded reaches with a commercial hand's 0.8 s fingers, touch, a "
         "user who waits for the grip and the compliant carry, leave one subject out, every reach once",
         _PROSTHESIS, split="subjects", seed=REACH_SEED, oracle="prosthesis-v1.csv"),  # fmt: skip
    Task("ProstheticGrasp-YCB-v1", "20 YCB items on minimum-jerk reaches, 30 episodes an item; 6 items held out",
         {"objects": "ycb"}, split="objects", train=YCB_TRAIN,
         held_out=YCB_HELD_OUT, episodes=30, oracle="ycb-v1.csv"),  # fmt: skip
    Task("ProstheticGrasp-Robust-v1", "the paper's world and 14 perturbation families at 3 levels each (object "
         "size, mass, friction and shape, the start, the reach's timing, tremor, sensor noise and delay, weaker "
         "fingers, YCB items), 30 episodes a cell", split="cells", episodes=30, families=ROBUST_FAMILIES),
    Task("ProstheticGrasp-Robust-v2", "Robust-v1 with its catalogue cells drawing only items the hand's oracle "
         "grasps in >= 90 % of 90 episodes (cans; fruit and balls; a box and the mug), 30 episodes a cell",
         split="cells", episodes=30, families=ROBUST_FAMILIES_V2),
    Task("ProstheticGrasp-Robust-Camera-v1", "the paper's world through the palm camera (O6), and the 5 families "
         "that change only what the camera sees (lighting, colours, image noise, the camera's mount, the table's "
         "pattern) at 3 levels each, 30 episodes a cell", {"obs_set": "O6"}, split="cells", episodes=30,
         families=CAMERA_FAMILIES),
    Task("ProstheticGrasp-Paper-Camera-v1", "the paper's world seen through the palm camera (O6), 100 episodes",
         {"obs_set": "O6"}),
    Task("ProstheticGrasp-Prosthesis-Camera-v1", "the prosthesis world through the palm camera (O6, whose sensed "
         "vector holds the touch readings)", {**_PROSTHESIS, "obs_set": "O6", "obs_extra": ""}, split="subjects",
         seed=REACH_SEED, oracle="prosthesis-v1.csv"),
)}  # fmt: skip
"""Every released task, by Gymnasium id."""


def tasks_markdown() -> str:
    """docs/tasks.md: a section per task (`python scripts/write_tasks_page.py` writes it)."""
    lines = ["# The tasks", "", "Written by `python scripts/write_tasks_page.py` from the registry "
             "(`prosthetic_grasp/tasks.py`); every option not named here is at its default, and all of them are "
             "pinned by `tests/data/tasks.json`. How to score a controller: [benchmark.md](benchmark.md). Each "
             "task is a Gymnasium id once the package is imported:", "", "```python", "import gymnasium as gym",
             "import prosthetic_grasp  # registers the tasks", "", 'env = gym.make("ProstheticGrasp-Reach-v1")',
             "```", ""]  # fmt: skip
    for t in TASKS.values():
        split = {"": "none (one world)", "subjects": "by subject, leave one subject out: each subject is scored by "
                 "policies that did not train on it", "objects": f"by item: train on {', '.join(t.train)}; held "
                 f"out: {', '.join(t.held_out)}", "cells": f"by grid cell: the nominal world, then each of "
                 f"{', '.join(t.families)} at levels 1-3"}[t.split]  # fmt: skip
        if t.split == "subjects":
            protocol = f"every recording once, recording i at the grasp point of seed {t.seed:,} + i"
        else:
            unit = {"objects": " an item", "cells": " a cell"}.get(t.split, "")
            protocol = f"{t.episodes} episodes{unit}, seeds {t.seed:,} + i"
        options = ", ".join(f"`{k}={v!r}`" for k, v in t.options.items()) or "none (the paper's world)"
        bound = f"the oracle of 48 scripted variants (env/assets/oracle/{t.oracle})" if t.oracle else "none"
        lines += [f"## {t.id}", "", f"{t.summary[0].upper()}{t.summary[1:]}.", "",
                  f"- options: {options}", f"- split: {split}", f"- protocol: {protocol}; {t.interval} intervals",
                  f"- bound: {bound}",
                  "", "```bash", f"prosthetic-grasp benchmark POLICY --tasks {t.id}", "```", ""]  # fmt: skip
    return "\n".join(lines)


def task(name: str) -> Task:
    """A task by id; a short name (Paper, reach, ycb-v1; without a version, the newest) is accepted. ValueError
    names the choices."""
    wanted = name.lower().removeprefix("prostheticgrasp-")
    for t in sorted(TASKS.values(), key=lambda t: -t.version):  # a name without a version: the newest
        short = t.id.lower().removeprefix("prostheticgrasp-")
        if wanted in (short, short.rsplit("-v", 1)[0]):
            return t
    raise ValueError(f"unknown task {name!r}; choose from {', '.join(TASKS)} (or all)")


def register_tasks() -> None:
    """Register every task with Gymnasium (each id once)."""
    import gymnasium as gym

    for t in TASKS.values():
        if t.id not in gym.registry:
            gym.register(id=t.id, entry_point=ENTRY_POINT, kwargs=dict(t.options))

