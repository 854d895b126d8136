"""Copy a sweep's results into docs/ and refresh its status line and table in docs/results.md.

    prosthetic-grasp experiment fig4b --seeds 5 --out runs/fig4b --report-only
    python scripts/sync_sweep_docs.py fig4b runs/fig4b --shared beta=0 beta=0.3

Copies results.csv, summary.json, summary.md and the figure, and each finished trial's metrics.csv (except
for the settings named by --shared, taken from another experiment by --reuse, whose data sit under that
experiment), then replaces the text between the `<!-- NAME-status -->` / `<!-- NAME-table -->` markers and
their closing markers.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import re
import shutil
import sys
from collections import defaultdict
from pathlib import Path

from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.studies import sweeps

DOCS = Path(__file__).resolve().parent.parent / "docs"


def _replace_block(text: str, marker: str, body: str) -> str:
    pattern = re.compile(rf"(<!-- {marker} -->\n).*?(<!-- /{marker} -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"error: docs/results.md has no <!-- {marker} --> block")
    return pattern.sub(lambda m: m.group(1) + body + m.group(2), text)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment", choices=sorted(sweeps.EXPERIMENTS))
    parser.add_argument("out", type=Path, help="the sweep's --out directory (after --report-only)")
    parser.add_argument("--shared", nargs="*", default=[], metavar="SETTING",
                        help="settings whose trial metrics are not copied (e.g. 'beta=0' 'beta=0.3')")  # fmt: skip
    args = parser.parse_args()
    name, out = args.experiment, args.out
    if not (out / "summary.md").exists():
        print(f"error: {out}/summary.md is missing; run 'prosthetic-grasp experiment {name} "
              f"--out {out} --report-only' first", file=sys.stderr)  # fmt: skip
        return 2
    spec = json.loads((out / "sweep.json").read_text())  # written by the sweep: its experiment and seeds
    if spec["experiment"] != name:
        print(f"error: {out} holds a {spec['experiment']} sweep, not {name}", file=sys.stderr)
        return 2
    data = DOCS / "data" / name
    (data / "trials").mkdir(parents=True, exist_ok=True)
    for f in ("results.csv", "summary.json", "summary.md"):
        shutil.copyfile(out / f, data / f)
    shutil.copyfile(out / f"{name}.png", DOCS / "img" / f"{name}.png")

    trials = sweeps.make_trials(name, spec["seeds"])
    with (out / "results.csv").open() as f:  # the trials the table covers, not those finished since
        reported = {(r["setting"], int(r["seed"])) for r in csv.DictReader(f)}
    finished = defaultdict(list)
    for t in trials:
        if (t.setting, t.seed) not in reported:
            continue
        finished[t.setting].append(t.seed)
        metrics = sweeps.trial_dir(out, t) / "metrics.csv"
        if t.setting not in args.shared:
            shutil.copyfile(metrics, data / "trials" / f"{t.name}.csv")
    done = sum(len(s) for s in finished.values())
    per_setting = "; ".join(
        f"{setting}: seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}"
        for setting, seeds in finished.items()
    )
    status = (f"Status on {datetime.date.today()}: {done} of {len(trials)} trials finished ({per_setting}). The same "
              "command resumes the rest; the table and figure below cover finished trials only.\n")  # fmt: skip
    if done == len(trials):
        status = f"All {len(trials)} trials finished ({datetime.date.today()}).\n"
    doc = DOCS / "results.md"
    text = _replace_block(doc.read_text(), f"{name}-status", status)
    text = _replace_block(text, f"{name}-table", (out / "summary.md").read_text())
    atomic_write_text(doc, text)
    print(f"{name}: {done} of {len(trials)} trials; docs/results.md, {data} and docs/img/{name}.png updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
