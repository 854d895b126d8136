"""The built-in catalogue of objects of daily life: graspable items of the YCB object set, each as a MuJoCo
primitive with its size, mass and surface material, and what any item (built-in or a lab's, object_files.py) must
satisfy.

Sizes and masses are the YCB set's published ones (Calli et al., "Benchmarking in manipulation research: the
YCB object and model set", IEEE Robotics & Automation Magazine 22(3), 2015, Table 1; the same table in
Calli et al., IJRR 36(3), 2017), rounded to the millimetre and gram. Shapes are the nearest primitive (a can a
cylinder, a bottle a box, a fruit a sphere or an ellipsoid, a mug a cylinder with a plate for a handle);
each is a solid of uniform density with the item's mass. Friction is a coefficient per surface material
(`FRICTION`, docs/differences.md gives the source); the object's value governs its contacts with the hand
and the table. Needs nothing but the scene's constants.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from prosthetic_grasp.env import scene_constants as sc

FRICTION: dict[str, float] = {
    "metal": 0.5,  # a printed or lacquered tin can
    "cardboard": 0.6,  # a printed carton
    "plastic": 0.5,  # a moulded bottle
    "ceramic": 0.6,  # a glazed mug
    "fruit": 0.7,  # skin (the YCB fruit are plastic replicas with a textured skin)
    "felt": 0.9,  # a tennis ball's cover
    "scene": 1.0,  # the paper's cylinder: MuJoCo's default coefficient, as the scene gives its object
}
"""Sliding friction coefficient of each surface material, against the hand's fingertips and the table."""

SIZE_LIMITS: dict[str, tuple[float, float]] = {"width": (0.02, 0.20), "height": (0.02, 0.40), "mass": (0.01, 3.0)}
"""(m, m, kg) what one hand can be asked to pick up at all: the widest horizontal extent, the height, the mass."""
@dataclass(frozen=True)
class CatalogueItem:
    """One item: its shape and its full dimensions (m), mass (kg) and surface material.

    `size`: cylinder (diameter, height); box (width across the approach, depth along it, height) at yaw 0;
    sphere (diameter,); ellipsoid (length, diameter), lying with its length horizontal; mug (diameter,
    height); capsule (diameter, length), lying.
    """

    name: str
    ycb: str  # the YCB set's number and name (a lab item: where its numbers come from)
    shape: str
    size: tuple[float, ...]
    mass: float
    material: str
    friction_coefficient: float | None = None  # a lab item's own coefficient instead of its material's
    front: bool | None = None  # a lab item's say on whether it has a front (None: as its shape)

    @property
    def turns(self) -> bool:
        """Whether it has a front, so its yaw matters (drawn at each reset)."""
        if self.front is not None:
            return self.front
        return self.shape in ("box", "mug", "ellipsoid", "capsule")

    @property
    def width(self) -> float:
        """Its widest horizontal extent (m)."""
        if self.shape == "box":
            return math.hypot(self.size[0], self.size[1])
        if self.shape == "mug":
            return self.size[0] + MUG_HANDLE_REACH
        return self.size[1] if self.shape == "capsule" else self.size[0]

    @property
    def height(self) -> float:
        """Its height standing (or lying) on the table (m)."""
        if self.shape in ("cylinder", "box", "mug"):
            return self.size[-1]
        return self.size[1] if self.shape == "ellipsoid" else self.size[0]

    @property
    def friction(self) -> float:
        """Its sliding friction coefficient: its own, or its material's."""
        return FRICTION[self.material] if self.friction_coefficient is None else self.friction_coefficient


PAPER_CYLINDER: str = "paper_cylinder"  # the item that is the scene's own object
MUG_HANDLE_REACH: float = 0.025  # (m) how far the handle stands out of the mug's wall
MUG_HANDLE_HALF: tuple[float, float, float] = (MUG_HANDLE_REACH / 2, 0.006, 0.03)  # (m) the plate's half-sizes

CATALOGUE: dict[str, CatalogueItem] = {
    item.name: item
    for item in (
        CatalogueItem("chips_can", "001 chips can", "cylinder", (0.075, 0.250), 0.205, "cardboard"),
        CatalogueItem("master_chef_can", "002 master chef can", "cylinder", (0.102, 0.139), 0.414, "metal"),
        CatalogueItem("cracker_box", "003 cracker box", "box", (0.158, 0.060, 0.210), 0.411, "cardboard"),
        CatalogueItem("sugar_box", "004 sugar box", "box", (0.089, 0.038, 0.175), 0.514, "cardboard"),
        CatalogueItem("tomato_soup_can", "005 tomato soup can", "cylinder", (0.066, 0.101), 0.349, "metal"),
        CatalogueItem("mustard_bottle", "006 mustard bottle", "box", (0.085, 0.050, 0.175), 0.603, "plastic"),
        CatalogueItem("tuna_fish_can", "007 tuna fish can", "cylinder", (0.085, 0.033), 0.171, "metal"),
        CatalogueItem("pudding_box", "008 pudding box", "box", (0.110, 0.035, 0.089), 0.187, "cardboard"),
        CatalogueItem("gelatin_box", "009 gelatin box", "box", (0.085, 0.028, 0.073), 0.097, "cardboard"),
        CatalogueItem("potted_meat_can", "010 potted meat can", "box", (0.097, 0.050, 0.082), 0.370, "metal"),
        CatalogueItem("banana", "011 banana", "capsule", (0.036, 0.190), 0.066, "fruit"),
        CatalogueItem("apple", "013 apple", "sphere", (0.075,), 0.068, "fruit"),
        CatalogueItem("lemon", "014 lemon", "ellipsoid", (0.068, 0.054), 0.029, "fruit"),
        CatalogueItem("peach", "015 peach", "sphere", (0.059,), 0.033, "fruit"),
        CatalogueItem("orange", "017 orange", "sphere", (0.073,), 0.047, "fruit"),
        CatalogueItem("plum", "018 plum", "sphere", (0.052,), 0.025, "fruit"),
        CatalogueItem("bleach_cleanser", "021 bleach cleanser", "box", (0.098, 0.065, 0.250), 1.131, "plastic"),
        CatalogueItem("mug", "025 mug", "mug", (0.080, 0.082), 0.118, "ceramic"),
        CatalogueItem("tennis_ball", "056 tennis ball", "sphere", (0.0647,), 0.058, "felt"),
        CatalogueItem("racquetball", "057 racquetball", "sphere", (0.0553,), 0.041, "plastic"),
        # The paper's object (scene.xml), not a YCB item.
        CatalogueItem(PAPER_CYLINDER, "- (the paper's cylinder)", "cylinder",
                      (2 * sc.OBJECT_RADIUS, 2 * sc.OBJECT_HALF_HEIGHT), sc.OBJECT_DENSITY * math.pi
                      * sc.OBJECT_RADIUS**2 * 2 * sc.OBJECT_HALF_HEIGHT, "scene"),  # fmt: skip
    )
}
"""Every modelled item, by name."""

YCB_ITEMS: tuple[str, ...] = tuple(name for name in CATALOGUE if name != PAPER_CYLINDER)
"""The items of the YCB set; `objects="ycb"` draws from them."""

def catalogue_facts(items: dict[str, CatalogueItem] | None = None) -> dict[str, dict[str, Any]]:
    """Every item's declaration (the built-in catalogue's, or `items`) with its derived width, height and friction
    coefficient (`objects --json`)."""
    return {name: {**{k: v for k, v in asdict(item).items() if k not in ("friction_coefficient", "front")},
                   "friction": item.friction, "width": item.width, "height": item.height}
            for name, item in (CATALOGUE if items is None else items).items()}  # fmt: skip


def catalogue_markdown(items: dict[str, CatalogueItem] | None = None) -> str:
    """The catalogue (or `items`) as a markdown table (size in cm, mass in g), with how `--objects` names them."""
    lines = ["| object | YCB | shape | size (cm) | mass (g) | material (friction) |", "|---|---|---|---|---|---|"]
    for name, item in (CATALOGUE if items is None else items).items():
        size = " x ".join(f"{100 * v:.1f}" for v in item.size)
        lines.append(f"| {name} | {item.ycb} | {item.shape} | {size} | {1000 * item.mass:.0f} | "
                     f"{item.material} ({item.friction:g}) |")  # fmt: skip
    if items is None:
        lines.append("--objects ycb draws from the YCB items (all but paper_cylinder); --objects NAME[,NAME...] "
                     "from those named, where ycb stands for all YCB items (e.g. ycb,paper_cylinder); a lab's own "
                     "items: --objects PATH.toml (docs/objects.md)")  # fmt: skip
    return "\n".join(lines)


def check_item(item: CatalogueItem) -> None:
    """ValueError if `item` is outside what a hand can be asked to pick up (SIZE_LIMITS)."""
    for what, value in (("width", item.width), ("height", item.height), ("mass", item.mass)):
        low, high = SIZE_LIMITS[what]
        if not (math.isfinite(value) and low <= value <= high):
            unit = "kg" if what == "mass" else "m"
            raise ValueError(f"object {item.name!r}: {what} {value:g} {unit} is outside the hand's range "
                             f"[{low:g}, {high:g}] {unit}")  # fmt: skip


for _item in CATALOGUE.values():
    check_item(_item)
