"""A lab's own objects: a TOML file of items in the built-in catalogue's form, named in `objects` by its path
(`--objects lab_items.toml`, or beside built-in names: `--objects ycb,lab_items.toml,cup:3`). docs/objects.md
shows the format:

    [items.coffee_cup]
    shape = "cylinder"          # cylinder, box, sphere, ellipsoid, mug or capsule
    size = [0.080, 0.095]       # m, per shape as in the built-in catalogue (cylinder: diameter, height)
    mass = 0.240                # kg
    material = "ceramic"        # a material of catalogue.FRICTION, or give friction = 0.6 instead
    front = false               # optional: its yaw is drawn at each reset (default: as the shape's)
    source = "measured in the lab, 2026-12"   # optional: where the numbers come from

Every item is checked as the built-in ones are (catalogue.SIZE_LIMITS); a problem is one line naming the file, the
item and the field.
"""

from __future__ import annotations

import math
import tomllib
from functools import cache
from pathlib import Path
from typing import Any

from prosthetic_grasp.env.catalogue import CATALOGUE, FRICTION, CatalogueItem, check_item

SHAPE_SIZES: dict[str, tuple[str, ...]] = {
    "cylinder": ("diameter", "height"),
    "box": ("width across the approach", "depth along it", "height"),
    "sphere": ("diameter",),
    "ellipsoid": ("length", "diameter"),
    "mug": ("diameter", "height"),
    "capsule": ("diameter", "length"),
}
"""What `size` holds for each shape (m), in order."""

REQUIRED: tuple[str, ...] = ("shape", "size", "mass")
OPTIONAL: tuple[str, ...] = ("material", "friction", "front", "source")
FRICTION_RANGE: tuple[float, float] = (0.1, 2.0)  # sliding friction coefficients a surface may be given


class ObjectFileError(ValueError):
    """A catalogue file that cannot be read, or an item in it that is not valid."""


def read_object_file(path: str) -> dict[str, CatalogueItem]:
    """The items of catalogue file `path`, by name, validated. ObjectFileError naming the file, item and field."""
    file = Path(path).expanduser()
    try:
        stat = file.resolve().stat()
    except OSError:
        raise ObjectFileError(f"objects file {path!r} not found (relative paths start at {Path.cwd()})") from None
    return dict(_read(str(file.resolve()), stat.st_mtime_ns, stat.st_size, path))


@cache
def _read(resolved: str, mtime_ns: int, size: int, shown: str) -> tuple[tuple[str, CatalogueItem], ...]:
    """Parse once per file version (its modification time and size)."""
    try:
        data = tomllib.loads(Path(resolved).read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ObjectFileError(f"objects file {shown!r} is not valid TOML: {exc}") from None
    unknown = [k for k in data if k != "items"]
    if unknown or not isinstance(data.get("items"), dict) or not data["items"]:
        raise ObjectFileError(f"objects file {shown!r}: put each item in an [items.NAME] table "
                              f"(found {', '.join(unknown) or 'no items'})")  # fmt: skip
    return tuple((name, _item(shown, name, fields)) for name, fields in data["items"].items())


def _item(file: str, name: str, fields: Any) -> CatalogueItem:
    def fail(field: str, problem: str) -> ObjectFileError:
        return ObjectFileError(f"objects file {file!r}, item {name!r}, field {field!r}: {problem}")

    if name in CATALOGUE or name == "ycb":
        raise fail("name", "a built-in item has this name; rename it (prosthetic-grasp objects lists them)")
    if not name.replace("_", "").replace("-", "").isalnum():
        raise fail("name", "use letters, digits, '_' or '-' only")
    if not isinstance(fields, dict):
        raise fail("name", "an item is a table of fields: shape, size, mass, material or friction")
    for field in REQUIRED:
        if field not in fields:
            raise fail(field, f"missing; an item needs {', '.join(REQUIRED)} and material or friction")
    extra = [k for k in fields if k not in (*REQUIRED, *OPTIONAL)]
    if extra:
        raise fail(extra[0], f"unknown field; the fields are {', '.join((*REQUIRED, *OPTIONAL))}")
    shape = fields["shape"]
    if shape not in SHAPE_SIZES:
        raise fail("shape", f"{shape!r} is not a shape; choose {', '.join(SHAPE_SIZES)}")
    size, wanted = fields["size"], SHAPE_SIZES[shape]
    if not (isinstance(size, list) and len(size) == len(wanted)
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in size)):  # fmt: skip
        raise fail("size", f"a {shape} takes [{', '.join(wanted)}] in m, got {size!r}")
    if not all(math.isfinite(v) and v > 0 for v in size):
        raise fail("size", f"every value must be a positive length in m, got {size!r}")
    mass = fields["mass"]
    if isinstance(mass, bool) or not isinstance(mass, int | float) or not math.isfinite(mass):
        raise fail("mass", f"a mass in kg, got {mass!r}")
    friction = fields.get("friction")
    material = fields.get("material", "custom" if friction is not None else None)
    if friction is None:
        if material is None:
            raise fail("material", f"missing; give a material ({', '.join(FRICTION)}) or a friction coefficient")
        if material not in FRICTION:
            raise fail("material", f"{material!r} is not a material; choose {', '.join(FRICTION)}, or give friction")
    elif isinstance(friction, bool) or not isinstance(friction, int | float) or not (
            FRICTION_RANGE[0] <= friction <= FRICTION_RANGE[1]):  # fmt: skip
        raise fail("friction", f"a sliding friction coefficient in [{FRICTION_RANGE[0]:g}, {FRICTION_RANGE[1]:g}], "
                               f"got {friction!r}")  # fmt: skip
    front = fields.get("front")
    if front is not None and not isinstance(front, bool):
        raise fail("front", f"true or false, got {front!r}")
    item = CatalogueItem(name, str(fields.get("source", f"lab item ({file})")), shape,
                         tuple(float(v) for v in size), float(mass), str(material),
                         None if friction is None else float(friction), front)  # fmt: skip
    try:
        check_item(item)
    except ValueError as exc:  # "object 'x': width 0.25 m is outside ...": say which field gives it
        field = "mass" if ": mass " in str(exc) else "size"
        raise fail(field, str(exc).split(": ", 1)[1]) from None
    return item
