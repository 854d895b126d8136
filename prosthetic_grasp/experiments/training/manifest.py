"""manifest.json: what made a folder of results. The command, the commit of the source (where it is a git checkout),
the package version, the machine, the date and the settings of the newest command that wrote the folder, and the
earlier ones (date, command, commit) in `history`, so a folder copied into docs/data says where it came from."""

from __future__ import annotations

import datetime
import json
import os
import platform
import shlex
import subprocess
import sys
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Any

from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.system_info import cpu_model

MANIFEST = "manifest.json"
HISTORY_KEPT = 50  # earlier commands listed (the newest first)
SOURCE = Path(__file__).resolve().parents[3]  # the checkout the package runs from, if it is one


@cache
def source_commit(source: Path = SOURCE) -> dict[str, Any] | None:
    """The git commit of the package's source and whether its tracked files differ from it; None where the package
    is not run from a git checkout (an installed wheel) or git is missing. Read once a process (two git calls):
    a sweep's worker starts many runs."""

    def git(*args: str) -> str:
        done = subprocess.run(["git", "-C", str(source), *args], capture_output=True, text=True, timeout=10,
                              check=True)  # fmt: skip
        return done.stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        changed = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "tracked_changes": changed}


def command_line(argv: Sequence[str] | None = None) -> str:
    """The command as a person would type it again (`prosthetic-grasp ...` for the console script)."""
    argv = list(sys.argv if argv is None else argv)
    program = "prosthetic-grasp" if Path(argv[0]).name in ("prosthetic-grasp", "__main__.py") else argv[0]
    return shlex.join([program, *argv[1:]])


def machine() -> dict[str, Any]:
    """The CPU, its cores, Python and the platform."""
    return {"cpu": cpu_model(), "cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform()}  # fmt: skip


def write_manifest(folder: Path, settings: dict[str, Any], command: str | None = None) -> Path:
    """Record in FOLDER/manifest.json that `command` (default: this process's) wrote it with `settings`."""
    from prosthetic_grasp import __version__

    path = Path(folder) / MANIFEST
    try:
        earlier = json.loads(path.read_text())
    except (OSError, ValueError):
        earlier = {}
    entry = {"date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
             "command": command or command_line(), "source": source_commit()}  # fmt: skip
    history = [] if not earlier else [{k: earlier.get(k) for k in entry}, *earlier.get("history", [])]
    manifest = {**entry, "package_version": __version__, "machine": machine(), "settings": settings,
                "history": history[:HISTORY_KEPT]}  # fmt: skip
    atomic_write_text(path, json.dumps(manifest, indent=1, default=str))
    return path
