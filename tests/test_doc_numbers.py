"""Every number in a table of docs/results.md and docs/benchmarks.md is found in a data file its section names
(scripts/check_doc_numbers.py), and the figures computed from data files are current (scripts/derived_figures.py)."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_number_in_a_docs_table_is_in_a_data_file_of_its_section(capsys):
    assert _script("check_doc_numbers").main([]) == 0, capsys.readouterr().out


def test_the_checker_finds_a_number_no_data_file_holds():
    check = _script("check_doc_numbers")
    page = ("## A study\n\nData: `docs/data/fig4a/`.\n\n| setting | final return | seeds |\n|---|---|---|\n"
            "| RL+IL | 41.9 [41.8, 42.0] | 5 |\n| made up | 1,234.5 | 5 |\n")  # fmt: skip
    checked, failures = check.table_failures(page)
    assert checked == 1 and failures == [("A study", [["made up", "1,234.5"]])]
    unsourced = check.table_failures(page.replace("`docs/data/fig4a/`", "no data"))[1]
    assert unsourced[0][1][0] == ["RL+IL", "41.9", "41.8", "42.0", "5"]


def test_the_figures_computed_from_data_files_are_current(capsys):
    assert _script("derived_figures").main(["--check"]) == 0, capsys.readouterr().out
