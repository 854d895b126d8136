"""The leave-one-subject-out study's world and the expert family's tables on it (the oracle).

What every fold of `experiment human-loso` shares: the study's options and subjects, each reach's grasp-point
seed, and one table per subject of the 48 family members tried on every one of its reaches
(`OUT/oracle/<subject>.csv`), from which the report reads the fixed rule and the oracle, and `expert=fold-rule`
each fold's own rule.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from prosthetic_grasp.env.options import OBSERVATION_LAYOUT, EnvOptions
from prosthetic_grasp.experiments.atomic_files import atomic_write_csv, atomic_write_text
from prosthetic_grasp.experiments.studies.process_pool import map_in_processes
from prosthetic_grasp.experiments.studies.solvability import (
    GRASP_POINT_SEED,
    TABLE_FIELDS,
    member_success,
    reach_outcomes,
    read_table,
)
from prosthetic_grasp.expert.scripted_expert import EXPERT_PRESETS, MEMBER_PREFIX, MEMBERS, member_index

NAME = "human-loso"
FOLD_RULE = "fold-rule"
"""expert=fold-rule: each fold's expert (what fills D', the residual's base) is the member of the family that
grasps most reaches of the fold's training subjects in the study's oracle tables: the fold's fixed rule."""


class LosoError(ValueError):
    """A leave-one-subject-out request that cannot run (too few subjects, no recordings)."""


def study_options(base: dict[str, Any]) -> EnvOptions:
    """The environment of the whole study: the base's options with every selected subject."""
    from prosthetic_grasp.experiments.training.config import ConfigError, make_config

    try:
        return make_config(**base).env
    except ConfigError as exc:
        raise LosoError(str(exc)) from None


def study_subjects(options: EnvOptions) -> list[str]:
    """The subjects of the study's recordings; at least two, or there is nothing to leave out."""
    if options.transport != "human":
        raise LosoError(f"human-loso trains and tests on recorded reaches; drop transport={options.transport}")
    subjects = sorted({r.subject for r in options.human_reaches()})
    if len(subjects) < 2:
        where = options.reaches or "the shipped recordings"
        raise LosoError(f"human-loso needs recordings of at least 2 subjects; {where} selects {len(subjects)} "
                        f"({', '.join(subjects)}): add subjects or give another --reaches")  # fmt: skip
    return subjects


def fold_rules(out: Path, subjects: Sequence[str]) -> dict[str, str]:
    """Each fold's fixed rule as an expert name (member:N): the member of the family that grasps most reaches of
    the fold's training subjects in the study's oracle tables (the rule a lab could choose without the held-out
    subject); LosoError when a subject's table is missing."""
    tables = {s: oracle_dir(out) / f"{s}.csv" for s in subjects}
    missing = [s for s, path in tables.items() if not path.exists()]
    if missing:
        raise LosoError(f"expert={FOLD_RULE} reads the oracle tables, and {oracle_dir(out)} lacks subject "
                        f"{', '.join(missing)}'s: run the study without --report-only first")  # fmt: skip
    rows = {s: read_table(path) for s, path in tables.items()}
    return {held: f"{MEMBER_PREFIX}{best_member([r for s in subjects if s != held for r in rows[s]])}"
            for held in subjects}  # fmt: skip


def best_member(rows: Sequence[dict[str, Any]]) -> int:
    """The member of the family that grasps most of `rows` (the first of equals)."""
    return int(np.argmax(member_success(rows).mean(0)))


def reach_seeds(options: EnvOptions) -> dict[str, int]:
    """Each reach's grasp-point seed: GRASP_POINT_SEED + its index among the study's reaches."""
    return {r.name: GRASP_POINT_SEED + i for i, r in enumerate(options.replace(subjects="").human_reaches())}


def oracle_dir(out: Path) -> Path:
    """Where a study keeps its oracle tables: OUT/oracle/<subject>.csv."""
    return out / "oracle"


def build_oracle(out: Path, options: EnvOptions, workers: int,
                 on_done: Callable[[int, Any], None] | None = None) -> None:  # fmt: skip
    """The expert family on every reach of the study, one table per subject (a table already there is kept)."""
    seeds = reach_seeds(options)
    for subject in study_subjects(options):
        path = oracle_dir(out) / f"{subject}.csv"
        if path.exists():
            continue
        names = [r.name for r in options.replace(subjects=subject).human_reaches()]
        jobs = [(options, name, seeds[name]) for name in names]
        rows = map_in_processes(reach_outcomes, jobs, workers, on_done=on_done)
        atomic_write_csv(path, rows, TABLE_FIELDS)


def oracle_world(options: EnvOptions) -> dict[str, Any]:
    """What an oracle table depends on: the study's world, whatever subjects it selects and the policy sees
    (OBSERVATION_LAYOUT: the expert family reads its own)."""
    return {k: v for k, v in options.replace(subjects="").as_dict().items() if k not in OBSERVATION_LAYOUT}


def take_oracle_tables(out: Path, options: EnvOptions, sources: Sequence[Path]) -> dict[str, Path]:
    """Copy into OUT/oracle the tables this study lacks from other human-loso studies (`--reuse`) of the same
    world; returns {subject: source}. A source of another world, or not a human-loso study, gives nothing."""
    missing = [s for s in study_subjects(options) if not (oracle_dir(out) / f"{s}.csv").exists()]
    taken: dict[str, Path] = {}
    world = oracle_world(options)
    for source in sources:
        try:
            spec = json.loads((source / "sweep.json").read_text())
            same = spec["experiment"] == NAME and oracle_world(study_options(spec["base"])) == world
        except (OSError, ValueError, KeyError, LosoError):
            same = False
        for subject in missing if same else ():
            table = oracle_dir(source) / f"{subject}.csv"
            if subject not in taken and table.exists():
                atomic_write_text(oracle_dir(out) / table.name, table.read_text())
                taken[subject] = source
    return taken


def oracle_reaches(out: Path, options: EnvOptions) -> int:
    """How many reaches the oracle has still to try."""
    done = {p.stem for p in oracle_dir(out).glob("*.csv")}
    return sum(r.subject not in done for r in options.human_reaches())


def expert_member(expert: str) -> int:
    """The family member that is the named expert (a preset, or member:N)."""
    if expert in MEMBERS:
        return int(expert.removeprefix(MEMBER_PREFIX))
    return member_index(EXPERT_PRESETS[expert])
