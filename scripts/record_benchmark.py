"""Run a benchmark and keep what it printed: OUT/<name>.txt (stdout and stderr, as shown) and OUT/manifest.json
(the command, the commit, the package version, the machine, the date), so the figures a docs table quotes from
it are found in a data file (scripts/check_doc_numbers.py).

    python scripts/record_benchmark.py docs/data/env-throughput -- python benchmarks/env_throughput.py --repeats 3
"""

from __future__ import annotations

import argparse
import datetime
import re
import shlex
import subprocess
import sys
from pathlib import Path

from prosthetic_grasp.experiments.atomic_files import atomic_write_text
from prosthetic_grasp.experiments.training.manifest import write_manifest

PROGRESS = re.compile(r"^[^|\n]*\d+%\|.*\|")  # a progress bar's line (tqdm): shown, not kept


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0], usage="%(prog)s OUT [--name NAME] -- COMMAND ...")
    p.add_argument("out", type=Path, help="the docs/data folder to write")
    p.add_argument("--name", default=None, help="the output file's name (default: today's date)")
    argv = sys.argv[1:]
    cut = argv.index("--") if "--" in argv else len(argv)
    args, command = p.parse_args(argv[:cut]), argv[cut + 1 :]
    if not command:
        p.error("give the benchmark's command after --")
    lines = []
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) as proc:
        for line in proc.stdout:
            print(line, end="", flush=True)
            line = line.rsplit("\r", 1)[-1]  # a redrawn line: its last state
            if not PROGRESS.match(line):
                lines.append(line)
    if proc.returncode:
        print(f"the benchmark exited with {proc.returncode}; nothing written", file=sys.stderr)
        return proc.returncode
    args.out.mkdir(parents=True, exist_ok=True)
    name = args.name or datetime.date.today().isoformat()
    atomic_write_text(args.out / f"{name}.txt", "".join(lines))
    write_manifest(args.out, {"output": f"{name}.txt"}, command=shlex.join(command))
    print(f"wrote {args.out / f'{name}.txt'} and {args.out / 'manifest.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
