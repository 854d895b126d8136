"""What an experiment is to the `prosthetic-grasp experiment` command: its trials, what runs after each is trained,
what it prepares before any trial and what it adds to the report. The sweep (sweeps.py) runs whatever plan a study
gives it; the registered studies are experiment.STUDIES: the paper's figures (`FigureSweep`), leaving one subject
out (human_loso.LeaveOneSubjectOut) and the daily-object generalist over seeds (daily_objects.DailyObjects). A new
study is one class with these three methods, registered there.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from prosthetic_grasp.experiments.studies.sweeps import EXPERIMENTS, AfterTraining, Trial, make_trials


@dataclass
class Plan:
    """The trials of one request, the base each trains on (the study's defaults and the request's settings, less
    what each trial sets itself), what sweep.json records of the request, and the step after training (if any)."""

    trials: list[Trial]
    base: dict[str, Any]
    spec_base: dict[str, Any]
    after: AfterTraining | None = None
    context: Any = None  # what the study's own steps need again (human-loso: the study's world)


@dataclass
class StudyReport:
    """What a study adds to the experiment's report: its summary, the files it wrote, and where the tables it
    prepared from came from (human-loso: the oracle tables taken from other studies, by subject)."""

    summary: dict[str, Any] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    taken_from: dict[str, Path] = field(default_factory=dict)
    headline: str = ""  # one line the command prints (human-loso: the mean success over held-out subjects)


class Study(Protocol):
    """One registered experiment. Each method raises ValueError (one line) for a request it cannot run."""

    name: str

    def plan(self, seeds: int, base: dict[str, Any], checkpoint: str) -> Plan:
        """The trials of `seeds` seeds on `base`; `checkpoint` is the policy an after-training step uses."""
        ...

    def prepare(self, out: Path, plan: Plan, sources: Sequence[Path], workers: int, progress: bool) -> StudyReport:
        """What must exist before the trials run (human-loso: the oracle tables); nothing for a figure."""
        ...

    def settle(self, out: Path, plan: Plan) -> Plan:
        """The trials as they will run, once `prepare` has made what they depend on (human-loso with
        expert=fold-rule: each fold's expert, read from the oracle tables); the plan itself for the others."""
        ...

    def report(self, out: Path, plan: Plan) -> StudyReport:
        """The study's own report of the trials finished so far, beside the sweep's table and figure."""
        ...


@dataclass
class FigureSweep:
    """A figure of the paper (sweeps.EXPERIMENTS): its settings over seeds; the sweep's table and figure are the
    report."""

    name: str

    def plan(self, seeds: int, base: dict[str, Any], checkpoint: str) -> Plan:
        if checkpoint != "final":
            raise ValueError(f"--checkpoint {checkpoint} chooses the policy of the held-out test: it is for "
                             "human-loso; a figure plots every test of its trials")  # fmt: skip
        return Plan(make_trials(self.name, seeds), base, base)

    def prepare(self, out: Path, plan: Plan, sources: Sequence[Path], workers: int, progress: bool) -> StudyReport:
        return StudyReport()

    def settle(self, out: Path, plan: Plan) -> Plan:
        return plan

    def report(self, out: Path, plan: Plan) -> StudyReport:
        return StudyReport()


FIGURES: tuple[FigureSweep, ...] = tuple(FigureSweep(name) for name in EXPERIMENTS)
