"""Every folder of docs/data says what made it (manifest.json) and is listed in docs/data/README.md."""

import json
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1] / "docs" / "data"
FOLDERS = sorted(p for p in DATA.iterdir() if p.is_dir())


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.name)
def test_a_docs_data_folder_has_a_manifest_of_its_command(folder):
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["command"] and manifest["date"] and manifest["source"]["commit"]
    if manifest.get("reconstructed"):  # made before commands wrote manifests: from the README's table and git
        assert folder.name in (DATA / "README.md").read_text()
