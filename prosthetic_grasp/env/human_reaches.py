"""Recorded human reach-and-lift motions: loading, validation and selection.

A recording is a hand path sampled at about 100 Hz, `t` (s, the recording's clock), `x` (m, z up) and
`q` (a unit quaternion, w first), with the phase times `start`, `reached` (the hand arrives at the
object), `top` (the lift ends), `retract` and `rest` in the same clock. Names are `SS_ST_NN`: subject,
start style and trial (the shipped set: subjects 01-08, start styles fl, fr, nl, nr, trials 01-16).

Two sources are read:
- the compact copy shipped with the package (`assets/human_reaches/reaches.npz`, see its README), and
- a directory in the original format (one `SS_ST_NN.json` per recording with one JSON object
  `{"t": ..., "x": [...], "q": [...]}` per line, and `meta/SS_ST_NN_meta.json` holding
  `[["start", t], ["reached", t], ...]`), so a lab can replay its own recordings.

Every recording is validated as it is loaded; a malformed one raises `ReachDataError` naming the file
and the fault. Needs no MuJoCo.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

PACKAGED_REACHES: Path = Path(str(resources.files("prosthetic_grasp.env") / "assets" / "human_reaches" / "reaches.npz"))
PHASES: tuple[str, ...] = ("start", "reached", "top", "retract", "rest")
REQUIRED_PHASES: tuple[str, ...] = ("start", "reached", "top")
QUATERNION_TOLERANCE: float = 1e-3  # largest allowed | |q| - 1 | before renormalizing.
PHASE_TOLERANCE: float = 0.05  # (s) how far `start` and `top` may lie outside the samples (they are marked by hand).
_NAME = re.compile(r"^([A-Za-z0-9]+)_([A-Za-z0-9]+)_([A-Za-z0-9]+)$")


class ReachDataError(ValueError):
    """A recording, a directory of recordings or a selection of them that cannot be used."""


@dataclass(frozen=True, eq=False)
class HumanReach:
    """One recorded reach: samples and phase times in the recording's clock."""

    name: str
    t: np.ndarray
    """(n,) sample times (s), strictly increasing"""
    x: np.ndarray
    """(n, 3) hand positions (m), z up, in the recording's frame"""
    q: np.ndarray
    """(n, 4) hand orientations, unit quaternions (w, x, y, z)"""
    phases: dict[str, float]
    """phase name -> time (s): at least start, reached and top"""

    @property
    def subject(self) -> str:
        return self.name.split("_")[0]

    @property
    def start_style(self) -> str:
        return self.name.split("_")[1]

    @property
    def duration(self) -> float:
        """Recorded time from the first to the last sample (s)."""
        return float(self.t[-1] - self.t[0])


def validate_reach(
    name: str, t: np.ndarray, x: np.ndarray, q: np.ndarray, phases: dict[str, float], source: str
) -> HumanReach:
    """Check one recording and return it with renormalized quaternions; ReachDataError names `source`."""

    def fault(message: str) -> ReachDataError:
        return ReachDataError(f"{source}: {message}")

    if not _NAME.match(name):
        raise fault(f"name {name!r} is not SUBJECT_STYLE_TRIAL (for example 01_fl_01)")
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    if t.ndim != 1 or len(t) < 2:
        raise fault(f"needs at least 2 samples, got {t.size}")
    if x.shape != (len(t), 3):
        raise fault(f"x must have shape ({len(t)}, 3), got {x.shape}")
    if q.shape != (len(t), 4):
        raise fault(f"q must have shape ({len(t)}, 4), got {q.shape}")
    for label, values in (("t", t), ("x", x), ("q", q)):
        bad = np.flatnonzero(~np.isfinite(values).reshape(len(t), -1).all(axis=1))
        if bad.size:
            raise fault(f"{label} is not finite at sample {int(bad[0])}")
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.flatnonzero(steps <= 0)[0])
        raise fault(f"time is not increasing at sample {i + 1} (t={t[i + 1]:.6f} after {t[i]:.6f})")
    norms = np.linalg.norm(q, axis=1)
    off = np.abs(norms - 1.0)
    if (off > QUATERNION_TOLERANCE).any():
        i = int(np.argmax(off))
        raise fault(f"q is not a unit quaternion at sample {i} (norm {norms[i]:.6f})")
    missing = [p for p in REQUIRED_PHASES if p not in phases]
    if missing:
        raise fault(f"phase times lack {', '.join(missing)}")
    for p, value in phases.items():
        if not math.isfinite(value):
            raise fault(f"phase {p!r} time is not finite")
    start, reached, top = (phases[p] for p in REQUIRED_PHASES)
    if not start <= reached <= top:
        raise fault(f"phases must satisfy start <= reached <= top, got {start:.3f}, {reached:.3f}, {top:.3f}")
    if not t[0] < reached < t[-1]:
        raise fault(f"reached={reached:.3f} s lies outside the recording [{t[0]:.3f}, {t[-1]:.3f}] s")
    if start < t[0] - PHASE_TOLERANCE or top > t[-1] + PHASE_TOLERANCE:
        raise fault(
            f"start={start:.3f} s or top={top:.3f} s lies more than {PHASE_TOLERANCE} s outside the recording"
            f" [{t[0]:.3f}, {t[-1]:.3f}] s"
        )
    q = q / norms[:, None]
    for array in (t, x, q):
        array.setflags(write=False)
    return HumanReach(name=name, t=t, x=x, q=q, phases={p: float(v) for p, v in phases.items()})


# --------------------------------------------------------------------------------------------------
# Original format: a directory of JSON-lines files and meta/ phase files.
def read_reach_file(path: str | Path, meta_path: str | Path | None = None) -> HumanReach:
    """Read and validate one `SS_ST_NN.json` with its `meta/SS_ST_NN_meta.json`."""
    path = Path(path)
    name = path.stem
    meta_path = Path(meta_path) if meta_path is not None else path.parent / "meta" / f"{name}_meta.json"
    t, x, q = [], [], []
    try:
        with path.open() as f:
            for line_no, line in enumerate(f, start=1):
                if not line.strip():
                    continue
                try:
                    sample = json.loads(line)
                    t.append(float(sample["t"]))
                    x.append([float(v) for v in sample["x"]])
                    q.append([float(v) for v in sample["q"]])
                except (ValueError, KeyError, TypeError) as exc:
                    raise ReachDataError(f"{path}: line {line_no} is not a sample {{t, x, q}} ({exc})") from None
    except OSError as exc:
        raise ReachDataError(f"{path}: cannot be read ({exc.strerror})") from None
    if any(len(v) != 3 for v in x) or any(len(v) != 4 for v in q):
        raise ReachDataError(f"{path}: each sample needs 3 values in x and 4 in q")
    try:
        entries = json.loads(meta_path.read_text())
        phases = {str(k): float(v) for k, v in entries}
    except OSError:
        raise ReachDataError(f"{path}: its phase file {meta_path} is missing") from None
    except (ValueError, TypeError) as exc:
        raise ReachDataError(f"{meta_path}: is not a list of [phase, time] pairs ({exc})") from None
    return validate_reach(name, np.array(t), np.array(x).reshape(-1, 3), np.array(q).reshape(-1, 4), phases, str(path))


def read_reach_directory(directory: str | Path) -> tuple[HumanReach, ...]:
    """All recordings of a directory in the original format, sorted by name."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ReachDataError(f"reaches directory {directory} does not exist")
    files = sorted(p for p in directory.glob("*.json") if _NAME.match(p.stem))
    if not files:
        raise ReachDataError(
            f"{directory} holds no recording: expected SUBJECT_STYLE_TRIAL.json files with meta/NAME_meta.json"
        )
    return tuple(read_reach_file(p) for p in files)


# --------------------------------------------------------------------------------------------------
# Compact format: one compressed .npz with every recording concatenated.
def save_reaches_npz(reaches: Sequence[HumanReach], path: str | Path) -> Path:
    """Write recordings to one compressed .npz (schema in assets/human_reaches/README.md), atomically."""
    path = Path(path)
    offsets = np.cumsum([0] + [len(r.t) for r in reaches])
    phases = np.array([[r.phases.get(p, np.nan) for p in PHASES] for r in reaches])
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(
        tmp,
        names=np.array([r.name for r in reaches]),
        offsets=offsets.astype(np.int64),
        t=np.concatenate([r.t for r in reaches]),
        x=np.concatenate([r.x for r in reaches]).astype(np.float32),
        q=np.concatenate([r.q for r in reaches]).astype(np.float32),
        phase_names=np.array(PHASES),
        phases=phases,
    )
    tmp.replace(path)
    return path


def read_reaches_npz(path: str | Path) -> tuple[HumanReach, ...]:
    """Read and validate every recording of a file written by `save_reaches_npz`."""
    path = Path(path)
    try:
        with np.load(path) as data:
            names, offsets = data["names"], data["offsets"]
            t, x, q = data["t"], data["x"], data["q"]
            phase_names, phases = [str(p) for p in data["phase_names"]], data["phases"]
    except (OSError, KeyError, ValueError) as exc:
        raise ReachDataError(f"{path}: not a reaches archive ({exc})") from None
    out = []
    for i, name in enumerate(names):
        a, b = int(offsets[i]), int(offsets[i + 1])
        marks = {p: float(v) for p, v in zip(phase_names, phases[i]) if not np.isnan(v)}
        out.append(validate_reach(str(name), t[a:b], x[a:b], q[a:b], marks, f"{path} [{name}]"))
    return tuple(out)


@lru_cache(maxsize=4)
def _load_cached(source: str) -> tuple[HumanReach, ...]:
    path = Path(source)
    return read_reaches_npz(path) if path.suffix == ".npz" else read_reach_directory(path)


def load_reaches(source: str | Path | None = None) -> tuple[HumanReach, ...]:
    """The shipped recordings (source None), a directory in the original format, or a .npz archive."""
    path = PACKAGED_REACHES if source is None or str(source) == "" else Path(source).expanduser().resolve()
    return _load_cached(str(path))


# --------------------------------------------------------------------------------------------------
def _as_list(value: str | Iterable[str] | None) -> list[str] | None:
    if value is None:
        return None
    items = value.split(",") if isinstance(value, str) else list(value)
    items = [str(v).strip() for v in items if str(v).strip()]
    return items or None


def select_reaches(
    reaches: Sequence[HumanReach],
    subjects: str | Iterable[str] | None = None,
    start_styles: str | Iterable[str] | None = None,
    names: str | Iterable[str] | None = None,
) -> tuple[HumanReach, ...]:
    """The recordings of the given subjects, start styles and names (each None or empty: all).

    Accepts lists or comma-separated strings ("01,02"). Unknown values and an empty result raise
    ReachDataError.
    """
    subjects, start_styles, names = _as_list(subjects), _as_list(start_styles), _as_list(names)
    known = {
        "subject": sorted({r.subject for r in reaches}),
        "start style": sorted({r.start_style for r in reaches}),
        "reach": sorted(r.name for r in reaches),
    }
    for label, wanted in (("subject", subjects), ("start style", start_styles), ("reach", names)):
        unknown = [w for w in wanted or [] if w not in known[label]]
        if unknown:
            shown = ", ".join(known[label][:10]) + (", ..." if len(known[label]) > 10 else "")
            raise ReachDataError(f"unknown {label} {', '.join(unknown)}; the recordings have {shown}")
    chosen = tuple(
        r
        for r in reaches
        if (subjects is None or r.subject in subjects)
        and (start_styles is None or r.start_style in start_styles)
        and (names is None or r.name in names)
    )
    if not chosen:
        raise ReachDataError(
            f"no recording matches subjects={subjects}, start_styles={start_styles}, reach_ids={names}"
        )
    return chosen
