"""The documentation site builds (mkdocs.yml) with no warning, and its API page is made from the docstrings."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_site_builds_strictly_with_an_api_reference(tmp_path):
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-f", str(ROOT / "mkdocs.yml"),
                           "-d", str(tmp_path / "site")], capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    for name in ("ProstheticGraspEnv", "EnvOptions", "ScriptedExpert", "GraspController", "plan_benchmark"):
        assert name in api
    assert (tmp_path / "site" / "leaderboard" / "index.html").exists()
