"""The leaderboard is written from score cards, and docs/leaderboard.md is what the command writes."""

import json
from pathlib import Path

from prosthetic_grasp.cli import main
from prosthetic_grasp.experiments.studies.leaderboard import leaderboard_markdown, read_cards

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _card(label, rate, n=512):
    k = round(rate * n)
    entry = {"task": "ProstheticGrasp-Reach-v1", "n": n, "successes": k, "rate": k / n, "ci95": [0.0, 1.0],
             "failures": {"knocked over": n - k, "never lifted": 0, "lifted, then dropped": 0},
             "units": {"01": {"held_out": True}}, "oracle": {"n": n, "successes": n, "rate": 0.93, "ci95": [0, 1]},
             "solvable": {"n": 10, "successes": 9, "rate": 0.9, "ci95": [0, 1]}}  # fmt: skip
    return {"controller": label, "label": label, "kind": "expert", "package_version": "0.4.0", "tasks": [entry]}


def test_controllers_are_ranked_by_success_beside_the_bound_and_the_published_figure(tmp_path, capsys):
    for label, rate in (("weak", 0.4), ("strong", 0.8)):
        (tmp_path / label).mkdir()
        (tmp_path / label / "score_card.json").write_text(json.dumps(_card(label, rate)))
    out = tmp_path / "board.md"
    assert main(["leaderboard", str(tmp_path / "weak"), str(tmp_path / "strong"), "--out", str(out)]) == 0
    text = out.read_text()
    table = text[text.index("## ProstheticGrasp-Reach-v1"):]
    assert table.index("| strong |") < table.index("| weak |")
    assert "Oracle bound" in text and "93.0 %" in text and "**75 %**" in text and "on solvable reaches" in text
    assert main(["leaderboard", str(tmp_path / "none"), "--out", str(out)]) == 2
    assert "no score_card.json in it or its subfolders" in capsys.readouterr().err
    assert main(["leaderboard", str(tmp_path), "--out", str(out)]) == 0  # a folder of card folders
    assert out.read_text() == text


def test_the_docs_leaderboard_is_generated_from_the_committed_cards():
    cards = read_cards([DOCS / "data" / "benchmark"])
    assert len(cards) >= 5, "docs/data/benchmark holds the baselines' score cards"
    assert (DOCS / "leaderboard.md").read_text() == leaderboard_markdown(cards), (
        "docs/leaderboard.md is not what the cards give: run "
        "prosthetic-grasp leaderboard docs/data/benchmark --out docs/leaderboard.md")
