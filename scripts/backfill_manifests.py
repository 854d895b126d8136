"""Give each docs/data folder made before commands wrote manifests a reconstructed manifest.json.

A folder without one gets `manifest.json` with `"reconstructed": true`: the command (or commands) that
docs/data/README.md names for it, its kind (experiment, command, hand-run), the git commit that last changed it and
that commit's date, the package version of that commit's pyproject.toml, and the settings of its sweep.json where
it has one. The machine was not recorded then, and the manifest says so. A folder that has a manifest (written by
the command itself since 2026-12-24) is left alone.

    python scripts/backfill_manifests.py
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data"


def git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True).stdout.strip()


def readme_rows() -> dict[str, dict[str, str]]:
    """{folder: {kind, command, used_in}} from the table of docs/data/README.md (a row may name several)."""
    rows = {}
    for line in (DATA / "README.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 4 or cells[0] in ("folder", "---"):
            continue
        command = "|".join(cells[2:-1])  # a command may hold '|' (fig4a|fig4b|fig4c)
        for name in (n.strip() for n in cells[0].split(",")):
            rows[name] = {"kind": cells[1], "command": command, "used_in": cells[-1]}
    return rows


def reconstructed(folder: Path, row: dict[str, str]) -> dict:
    commit = git("log", "-1", "--format=%H", "--", str(folder.relative_to(ROOT)))
    if not commit:
        raise SystemExit(f"{folder.relative_to(ROOT)}: not committed yet; commit it, then run this again")
    date = git("log", "-1", "--format=%cI", commit)
    pyproject = git("show", f"{commit}:pyproject.toml")
    version = re.search(r'^version = "([^"]+)"', pyproject, re.M)
    sweep = folder / "sweep.json"
    return {
        "reconstructed": True,
        "note": "written afterwards by scripts/backfill_manifests.py from docs/data/README.md and git history; "
        "the command did not record it",
        "date": date, "command": row["command"], "kind": row["kind"], "used_in": row["used_in"],
        "source": {"commit": commit, "tracked_changes": None},
        "package_version": version.group(1) if version else None,
        "machine": "not recorded (see the docs section that uses the folder)",
        "settings": json.loads(sweep.read_text()) if sweep.is_file() else {},
        "history": [],
    }  # fmt: skip


def main() -> None:
    rows = readme_rows()
    for folder in sorted(p for p in DATA.iterdir() if p.is_dir()):
        if (folder / "manifest.json").exists():
            continue
        if folder.name not in rows:
            raise SystemExit(f"{folder.name}: not in docs/data/README.md's table; add its row first")
        (folder / "manifest.json").write_text(json.dumps(reconstructed(folder, rows[folder.name]), indent=1) + "\n")
        print(f"wrote {folder.relative_to(ROOT)}/manifest.json")


if __name__ == "__main__":
    main()
