"""Which tables of docs/results.md and docs/benchmarks.md hold numbers that no data file of their section has.

For each Markdown table, the section it sits in (from its heading to the next) names data files or folders
(`docs/data/...` or `data/...`); every number in the table's body cells (not the first column, not inside
backticks) must be found among the numbers of those files, as written or as a fraction, a percentage, seconds
or minutes of one, to the precision the table prints. Prints each table that fails and a count; exit code 1 when
any fails. A first measure for issue 45's "each number in a table is found in a data file" (not yet a test: most
older tables have no data file to find them in).

    python scripts/check_doc_numbers.py
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"
NUMBER = re.compile(r"(?<![\w.])-?\d[\d,]*(?:\.\d+)?")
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
    values: set[float] = set()
    for ref in refs:
        path = DOCS.parent / ref if ref.startswith("docs/") else DOCS / ref
        files = [path] if path.is_file() else list(path.rglob("*")) if path.is_dir() else []
        for f in files:
            if f.is_file() and f.suffix in (".csv", ".json", ".jsonl", ".md", ".txt"):
                values |= {float(t.replace(",", "")) for t in NUMBER.findall(f.read_text(errors="ignore"))}
    return values


def found(token: str, values: set[float]) -> bool:
    value = float(token.rstrip(",").replace(",", ""))
    digits = len(token.rstrip(",").split(".")[1]) if "." in token else 0
    tolerance = 0.5 * 10**-digits + 1e-9
    return any(abs(x - value) <= tolerance for v in values for x in (v, 100 * v, v / 60, 60 * v))


def main() -> int:
    checked = failing = 0
    for page in PAGES:
        for head, body in sections((DOCS / page).read_text()):
            values = numbers_of(set(re.findall(r"(?:docs/)?data/[\w\-./]+\w", body)))
            for table in tables(body):
                cells = [c for row in table[2:] for c in row.strip("|").split("|")[1:]]
                tokens = [t for c in cells for t in NUMBER.findall(re.sub(r"`[^`]*`", "", c))]
                missing = [t for t in tokens if not found(t, values)]
                checked += 1
                if missing:
                    failing += 1
                    print(f"{page} {head.strip('# ')[:70]}: {len(missing)} of {len(tokens)} not found, e.g. "
                          f"{', '.join(missing[:5])}")  # fmt: skip
    print(f"{failing} of {checked} tables hold numbers their section's data files do not")
    return 1 if failing else 0


if __name__ == "__main__":
    sys.exit(main())
