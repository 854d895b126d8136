"""The `objects` option and the items it draws: which items an option names (built-in ones, a lab's catalogue
files), and writing an item into the scene's object geom and body.

With `objects` set (EnvOptions: "ycb", names, or both, e.g. "ycb,paper_cylinder"), each reset draws one item
uniformly (or by weights, "ycb,paper_cylinder:5") and, for items that have a front (boxes, bottles, the mug, the
banana), a yaw uniform in [0, 2 pi) about the vertical relative to the hand's approach; items without one rest
unturned, as the paper's cylinder does. The paper's cylinder stays the default object (objects="") and its world is
untouched; `paper_cylinder` is the same cylinder as an item (its episodes match the paper world's within 2e-6), so
a mix can hold it. The items themselves: catalogue.py; a lab's own: object_files.py.
Needs no task: only the model.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from prosthetic_grasp.env.catalogue import CATALOGUE, MUG_HANDLE_HALF, YCB_ITEMS, CatalogueItem, check_item
from prosthetic_grasp.env.model_draws import PlacedObject, solid_volume_and_inertia
from prosthetic_grasp.env.object_files import read_object_file
from prosthetic_grasp.env.randomization import ObjectDefaults

HANDLE_GEOM: str = "object_handle"  # the mug's handle: a second geom of the object body, added when a mug can be drawn

MAX_DRAW_WEIGHT: int = 100
"""The largest weight `NAME:K` may give an item in an `objects` draw."""


_LAB_ITEMS: dict[str, CatalogueItem] = {}
"""The items of the catalogue files (object_files.py) this process has read, by name."""


def item_named(name: str, objects: str = "") -> CatalogueItem:
    """The built-in item `name`, or a lab item of a catalogue file; `objects` (the option that names the files)
    is read first when this process has not read its files yet (an environment unpickled in a worker)."""
    if name not in CATALOGUE and name not in _LAB_ITEMS and objects:
        object_draw(objects)
    return CATALOGUE.get(name) or _LAB_ITEMS[name]


def _token(token: str) -> tuple[str, str, str]:
    """(catalogue file or "", item name or "" for all of the file's, weight text) of a token of `objects`:
    NAME, NAME:K, PATH.toml, PATH.toml:K, PATH.toml:NAME or PATH.toml:NAME:K."""
    end = token.lower().find(".toml")
    if end < 0:
        name, _, count = token.partition(":")
        return "", name.strip(), count
    path, rest = token[: end + 5], [p.strip() for p in token[end + 5 :].split(":")[1:]]
    count = rest.pop() if rest and rest[-1].isdigit() else ""
    if len(rest) > 1 or (token[end + 5 :] and not token[end + 5 :].startswith(":")):
        raise ValueError(f"object {token!r}: a catalogue file is named PATH.toml, PATH.toml:NAME or either with :K")
    return path, (rest[0] if rest else ""), count


def one_item(objects: str, name: str) -> str:
    """The `objects` option that draws only item `name` of `objects` (a built-in name, or FILE.toml:NAME)."""
    if name in CATALOGUE:
        return name
    for path, _, _ in map(_token, objects.split(",")):
        if path and name in _file_items(path):
            return f"{path}:{name}"
    raise ValueError(f"object {name!r} is not among objects={objects!r}")


def _file_items(path: str) -> dict[str, CatalogueItem]:
    """The items of catalogue file `path` (object_files.py), remembered in _LAB_ITEMS."""
    items = read_object_file(path)
    for name, item in items.items():
        known = _LAB_ITEMS.get(name, item)
        if (known.shape, known.size, known.mass, known.friction, known.turns) != (
                item.shape, item.size, item.mass, item.friction, item.turns):  # fmt: skip
            raise ValueError(f"object {name!r} of {path!r} differs from an item of that name already read from "
                             "another catalogue file; give one of them another name")  # fmt: skip
    _LAB_ITEMS.update(items)
    return items


def object_draw(text: str) -> tuple[tuple[str, int], ...]:
    """The items of an `objects` option with their weights in the draw: "" (none: the paper's cylinder as the
    scene holds it), or names joined by commas, where "ycb" stands for all YCB items, a path ending in .toml for
    every item of that catalogue file (object_files.py; its names may then be used too), PATH.toml:NAME for one
    of them, and `NAME:K` or `PATH:K` (K an integer 1-100) draws that item K times as often as a weight-1 item (e.g.
    "ycb,paper_cylinder:5"). An item named twice keeps its first place and its largest weight. ValueError
    naming the problem and the choices."""
    if not text:
        return ()
    tokens = [n.strip() for n in text.split(",")]
    if not any(tokens):
        raise ValueError(f"objects={text!r} names no object; give ycb or names from: {', '.join(CATALOGUE)}")
    parsed = [_token(t) for t in tokens]
    files = {path: _file_items(path) for path, _, _ in parsed if path}
    lab = {n: item for items in files.values() for n, item in items.items()}
    weights: dict[str, int] = {}
    for token, (path, name, count) in zip(tokens, parsed):
        if path and not name:
            members = tuple(files[path])
        elif path:
            if name not in files[path]:
                raise ValueError(f"object {token!r}: {path!r} has no item {name!r}; it has {', '.join(files[path])}")
            members = (name,)
        elif name in CATALOGUE or name in lab:
            members = (name,)
        elif name == "ycb":
            members = YCB_ITEMS
        else:
            raise ValueError(f"unknown object {name!r}; choose ycb, a catalogue file (.toml, docs/objects.md) or "
                             f"from: {', '.join(CATALOGUE)}")  # fmt: skip
        weight = 1
        if count:
            if not (count.strip().isdigit() and 1 <= int(count) <= MAX_DRAW_WEIGHT):
                raise ValueError(f"object {token!r}: the weight after ':' must be an integer from 1 to "
                                 f"{MAX_DRAW_WEIGHT}, e.g. paper_cylinder:5")  # fmt: skip
            weight = int(count)
        for item in members:
            check_item(CATALOGUE.get(item) or lab[item])
            weights[item] = max(weight, weights.get(item, 0))
    return tuple(weights.items())


def parse_objects(text: str) -> tuple[str, ...]:
    """The item names of an `objects` option (object_draw without the weights), each once."""
    return tuple(name for name, _ in object_draw(text))


def add_handle(spec: mujoco.MjSpec, object_body: str) -> None:
    """Give the object body of scene `spec` the mug's handle, switched off (no contacts, invisible, massless)."""
    spec.body(object_body).add_geom(name=HANDLE_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX, size=list(MUG_HANDLE_HALF),
                                    contype=0, conaffinity=0, rgba=[0.85, 0.85, 0.8, 0.0], mass=0.0)  # fmt: skip


def _unit_inertia(item: CatalogueItem) -> np.ndarray:
    """Principal inertia per unit mass (m^2) of the item as a uniform solid, in its body frame."""
    s = item.size
    if item.shape in ("cylinder", "mug"):
        return solid_volume_and_inertia("cylinder", s[0] / 2, s[1])[1]
    if item.shape == "sphere":
        return np.full(3, 0.1 * s[0] ** 2)
    if item.shape == "box":
        width, depth, height = s  # width along the body's y, depth along x
        return np.array([width**2 + height**2, depth**2 + height**2, width**2 + depth**2]) / 12
    if item.shape == "ellipsoid":  # length along x
        a, b = s[0] / 2, s[1] / 2
        return np.array([2 * b * b, a * a + b * b, a * a + b * b]) / 5
    r, length = s[0] / 2, s[1]  # capsule lying along x, as a cylinder of the same length
    return np.array([r * r / 2, (3 * r * r + length * length) / 12, (3 * r * r + length * length) / 12])


def place_item(model: mujoco.MjModel, geom: int, body: int, handle: int, defaults: ObjectDefaults,
               item: CatalogueItem, turn: float) -> PlacedObject:  # fmt: skip
    """Write `item` into the object's geom (and the handle geom, -1 if the scene has none) and body; `turn`
    (rad) is its yaw relative to the hand's approach, which sets how far its surface stands towards the hand."""
    g, s = mujoco.mjtGeom, item.size
    c, n = abs(math.cos(turn)), abs(math.sin(turn))
    if item.shape in ("cylinder", "mug"):
        r, half = s[0] / 2, s[1] / 2
        gtype, size, aabb, rest, reach = g.mjGEOM_CYLINDER, [r, half, 0.0], [r, r, half], half, r
    elif item.shape == "box":  # width across the approach (y at yaw 0), depth along it (x)
        hy, hx, half = s[0] / 2, s[1] / 2, s[2] / 2
        gtype, size, aabb, rest, reach = g.mjGEOM_BOX, [hx, hy, half], [hx, hy, half], half, hx * c + hy * n
    elif item.shape == "sphere":
        r = s[0] / 2
        gtype, size, aabb, rest, reach = g.mjGEOM_SPHERE, [r, 0.0, 0.0], [r, r, r], r, r
    elif item.shape == "ellipsoid":  # length along x, lying
        a, b = s[0] / 2, s[1] / 2
        gtype, size, aabb, rest, reach = g.mjGEOM_ELLIPSOID, [a, b, b], [a, b, b], b, math.hypot(a * c, b * n)
    else:  # capsule lying along x
        r, cyl = s[0] / 2, max(s[1] / 2 - s[0] / 2, 0.0)
        gtype, size, aabb, rest, reach = g.mjGEOM_CAPSULE, [r, cyl, 0.0], [r, r, cyl + r], r, cyl * c + r
    model.geom_type[geom] = gtype
    model.geom_size[geom] = size
    model.geom_aabb[geom] = [0.0, 0.0, 0.0, *aabb]  # (in the geom's frame: a capsule's axis is its z)
    model.geom_rbound[geom] = float(np.linalg.norm(aabb))  # (a safe bound for the collision pre-check)
    model.geom_quat[geom] = [math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0] if item.shape == "capsule" else [1, 0, 0, 0]
    model.geom_sameframe[geom] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE  # (compiled at the body's frame: now turned)
    model.geom_friction[geom] = [item.friction, *defaults.friction[1:]]
    model.geom_priority[geom] = 1  # the item's friction governs its contacts
    model.body_mass[body] = item.mass
    model.body_inertia[body] = item.mass * _unit_inertia(item)
    if handle >= 0:
        mug = item.shape == "mug"
        model.geom_contype[handle] = model.geom_conaffinity[handle] = 1 if mug else 0
        model.geom_rgba[handle, 3] = 1.0 if mug else 0.0
        model.geom_pos[handle] = [s[0] / 2 + MUG_HANDLE_HALF[0], 0.0, 0.0] if mug else [0.0, 0.0, 0.0]
        model.geom_sameframe[handle] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
        model.geom_friction[handle] = model.geom_friction[geom]
        model.geom_priority[handle] = 1
    return PlacedObject(rest, reach, item.height)
