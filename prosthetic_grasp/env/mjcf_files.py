"""The files a hand's MJCF names, made usable from the scene: the merged scene is compiled from a string, which
has no folder, so every relative path must become absolute first."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

ASSET_FILES: tuple[str, ...] = ("mesh", "texture", "hfield", "skin", "model")
"""Elements whose `file` names an asset (a model asset is what <attach> places)."""
MAX_INCLUDE_DEPTH = 8


def resolve_files(root: ET.Element, folder: Path) -> None:
    """In place: each <include> replaced by the included file's contents, each asset file an absolute path
    (meshes and skins under the compiler's meshdir, textures and height fields under its texturedir); ValueError
    naming a file that is missing or not XML."""
    expand_includes(root, folder)
    compiler = root.find("compiler")
    meshdir = folder / (compiler.get("meshdir", "") if compiler is not None else "")
    texturedir = folder / (compiler.get("texturedir", "") if compiler is not None else "")
    under = {"mesh": meshdir, "skin": meshdir, "texture": texturedir, "hfield": texturedir, "model": folder}
    for element in root.iter():
        if element.tag in ASSET_FILES and element.get("file"):
            element.set("file", str((under[element.tag] / element.get("file", "")).resolve()))


def expand_includes(element: ET.Element, folder: Path, depth: int = 0) -> None:
    """Replace each <include file=...> under `element` by the children of that file's <mujoco>, its path taken
    from `folder` (MuJoCo's rule: includes are relative to the main file's folder)."""
    for i, child in enumerate(list(element)):
        if child.tag != "include":
            expand_includes(child, folder, depth)
            continue
        path = (folder / child.get("file", "")).resolve()
        if depth >= MAX_INCLUDE_DEPTH:
            raise ValueError(f"<include> nested deeper than {MAX_INCLUDE_DEPTH} at {path}")
        if not path.is_file():
            raise ValueError(f"<include file={child.get('file', '')!r}> does not exist at {path}")
        try:
            included = ET.parse(path).getroot()
        except ET.ParseError as exc:
            raise ValueError(f"included file {path} is not XML: {exc}") from None
        expand_includes(included, folder, depth + 1)
        element.remove(child)
        for j, part in enumerate(included):
            element.insert(i + j, part)
