"""Which tables of docs/results.md and docs/benchmarks.md hold numbers that no data file of their section has.

For each Markdown table, the section it sits in (from its heading to the next) names data files or folders
(`docs/data/...` or `data/...`); every number in the table's body cells (not the first column, not inside
backticks) must be found among the numbers of those files, as written or as a fraction, a percentage, seconds
or minutes of one, to the precision the table prints. Prints each table that fails and a count; exit code 1 when
any fails (tests/test_doc_numbers.py). A figure computed from per-episode files (a pooled rate and its interval)
is written beside them by scripts/derived_figures.py; a benchmark's printout is kept by scripts/record_benchmark.py.

    python scripts/check_doc_numbers.py [--verbose]
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"
# A number in a table: thousands grouped by commas (110,829), not a label's digits (4a, O5, 2x).
NUMBER = re.compile(r"(?<![\w.,])-?(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?(?![\w.]|,\d{3})")
DATA_NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")  # in a data file, where commas separate
PAGES = ("results.md", "benchmarks.md")


def sections(text: str) -> list[tuple[str, str]]:
    """(heading, body) of each level-2 or level-3 section."""
    parts, out, head = re.split(r"(?m)^(#{2,3} .*)$", text), [], "(top)"
    for part in parts:
        if re.match(r"#{2,3} ", part):
            head = part
        else:
            out.append((head, part))
    return out


def tables(body: str) -> list[list[str]]:
    found, rows = [], []
    for line in [*body.splitlines(), ""]:
        if line.startswith("|"):
            rows.append(line)
        elif rows:
            found.append(rows)
            rows = []
    return found


def numbers_of(refs: set[str]) -> set[float]:
    """Every number in the study folders that `refs` name (data/<study>/..., a file, folder or glob in one)."""
    values: set[float] = set()
    for ref in refs:
        # a file, folder or glob under docs/data/<study>/ names that study's folder: its files hold the section's data
        study = DOCS / "data" / ref.removeprefix("docs/").split("/")[1]
        files = list(study.rglob("*")) if study.is_dir() else []
        for f in files:
            if f.is_file() and f.suffix in (".csv", ".json", ".jsonl", ".md", ".txt"):
                values |= {float(t) for t in DATA_NUMBER.findall(f.read_text(errors="ignore"))}
    return values


def found(token: str, values: set[float]) -> bool:
    value = float(token.replace(",", ""))
    digits = len(token.split(".")[1]) if "." in token else 0
    tolerance = 0.5 * 10**-digits + 1e-9
    return any(abs(x - value) <= tolerance for v in values for x in (v, 100 * v, v / 60, 60 * v))


def _body_numbers(row: str) -> list[str]:
    """The numbers of a table row's cells but the first, outside backticks."""
    return NUMBER.findall(re.sub(r"`[^`]*`", "", "|".join(row.strip("|").split("|")[1:])))


def table_failures(text: str) -> tuple[int, list[tuple[str, list[list[str]]]]]:
    """(tables checked, [(section heading, [[row label, missing number, ...], ...]) for each failing table])."""
    checked, failures = 0, []
    for head, body in sections(text):
        values = numbers_of(set(re.findall(r"(?:docs/)?data/[\w\-./*]+[\w*]", body)))
        for table in tables(body):
            checked += 1
            rows = [[row.split("|")[1].strip()[:40], *lost] for row in table[2:]
                    if (lost := [t for t in _body_numbers(row) if not found(t, values)])]  # fmt: skip
            if rows:
                failures.append((head.strip("# ").strip(), rows))
    return checked, failures


def main(argv: list[str] | None = None) -> int:
    verbose = "--verbose" in (sys.argv[1:] if argv is None else argv)
    checked = failing = 0
    for page in PAGES:
        n, failures = table_failures((DOCS / page).read_text())
        checked, failing = checked + n, failing + len(failures)
        for head, rows in failures:
            missing = [t for row in rows for t in row[1:]]
            print(f"{page} {head[:70]}: {len(missing)} not found, e.g. {', '.join(missing[:5])}")
            for row in rows if verbose else ():
                print(f"    {row[0]}: {' '.join(row[1:])}")
    print(f"{failing} of {checked} tables hold numbers their section's data files do not")
    return 1 if failing else 0


if __name__ == "__main__":
    sys.exit(main())
