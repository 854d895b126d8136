"""Atomic, checksummed checkpoints with fallback to the previous valid one."""

from __future__ import annotations

import hashlib
import io
import json
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any

import torch

from prosthetic_grasp.experiments.atomic_files import atomic_write_bytes, atomic_write_text

CHECKPOINT_DIR = "checkpoints"


def package_versions() -> dict[str, str]:
    """Versions of the packages a checkpoint depends on."""
    out = {}
    for name in ("prosthetic-grasp", "torch", "mujoco", "numpy", "gymnasium"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "unknown"
    return out


def save_checkpoint(run_dir: Path, state: dict[str, Any], frames: int, keep: int) -> Path:
    """Write `state` as checkpoints/ckpt_<frames>.pt plus a .json with its sha256; keep the newest `keep`."""
    buf = io.BytesIO()
    torch.save(state, buf)
    data = buf.getvalue()
    folder = run_dir / CHECKPOINT_DIR
    path = folder / f"ckpt_{frames:010d}.pt"
    atomic_write_bytes(path, data)
    meta = {
        "file": path.name,
        "sha256": hashlib.sha256(data).hexdigest(),
        "bytes": len(data),
        "frames": frames,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "versions": package_versions(),
    }
    # The metadata goes last: a checkpoint without it is incomplete and is skipped on resume.
    atomic_write_text(path.with_suffix(".json"), json.dumps(meta, indent=1))
    prune_checkpoints(run_dir, keep)
    return path


def prune_checkpoints(run_dir: Path, keep: int) -> None:
    """Delete all but the newest `keep` checkpoints of a run."""
    for old in sorted((run_dir / CHECKPOINT_DIR).glob("ckpt_*.pt"))[:-keep]:
        old.with_suffix(".json").unlink(missing_ok=True)
        old.unlink(missing_ok=True)


def list_checkpoints(run_dir: Path) -> list[Path]:
    """Checkpoint files of a run, newest first."""
    return sorted((run_dir / CHECKPOINT_DIR).glob("ckpt_*.pt"), reverse=True)


class CorruptCheckpointError(RuntimeError):
    """A checkpoint file is truncated, altered or unreadable."""


def load_checkpoint(path: Path) -> dict[str, Any]:
    """Load one checkpoint after checking its size and sha256 against its .json."""
    meta_path = path.with_suffix(".json")
    if not path.is_file():
        raise CorruptCheckpointError(f"{path}: not a file")
    if not meta_path.exists():
        raise CorruptCheckpointError(f"{path}: no {meta_path.name} (the write did not finish)")
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise CorruptCheckpointError(f"{meta_path}: unreadable ({exc})") from None
    data = path.read_bytes()
    if len(data) != meta.get("bytes") or hashlib.sha256(data).hexdigest() != meta.get("sha256"):
        raise CorruptCheckpointError(f"{path}: checksum mismatch (truncated or altered)")
    try:
        return torch.load(io.BytesIO(data), weights_only=False)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means the file is unusable
        raise CorruptCheckpointError(f"{path}: cannot be loaded ({type(exc).__name__})") from None


def load_latest_valid(run_dir: Path) -> tuple[dict[str, Any], Path] | None:
    """The newest checkpoint that passes its checks; each bad one is reported in one line and skipped."""
    for path in list_checkpoints(run_dir):
        try:
            return load_checkpoint(path), path
        except CorruptCheckpointError as exc:
            print(f"warning: corrupt checkpoint skipped: {exc}; falling back to the previous one", file=sys.stderr)
    return None
