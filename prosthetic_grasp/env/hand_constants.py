"""Names, sizes and limits of the hand and scene in `assets/grasp_scene.xml`.

Every name the environment reads from the model lives here, so a renamed body or joint breaks in one
place. Units: metres, kilograms, seconds, radians.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

SCENE_XML: Path = Path(str(resources.files("prosthetic_grasp.env") / "assets" / "grasp_scene.xml"))

FINGERS: tuple[str, ...] = ("index", "middle", "ring", "little", "thumb")
"""The five digits, in the order of the per-finger action and the actuators."""

HAND_JOINTS: tuple[str, ...] = (
    "index_proximal",
    "index_distal",
    "middle_proximal",
    "middle_distal",
    "ring_proximal",
    "ring_distal",
    "little_proximal",
    "little_distal",
    "thumb_rotation",
    "thumb_proximal",
    "thumb_distal",
)
"""The 11 hinge joints of the hand, in observation order (the model's qpos order)."""

PROXIMAL_JOINTS: tuple[str, ...] = tuple(f"{f}_proximal" for f in FINGERS)
"""The actuated joints, one per digit; closure h is read from these."""

FINGER_ACTUATORS: tuple[str, ...] = tuple(f"{f}_act" for f in FINGERS)
THUMB_ROTATION_ACTUATOR: str = "thumb_rotation_hold"

# Joint value when the digit is fully open and fully closed (rad). The thumb closes towards negative angles.
PROXIMAL_OPEN: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
PROXIMAL_CLOSED: tuple[float, ...] = (1.57, 1.57, 1.57, 1.57, -0.57)

THUMB_ROTATION_OPPOSED: float = 1.05  # (rad) the thumb rotation is held here, opposed to the fingers.
THUMB_DISTAL_RATIO: float = 0.9  # thumb distal angle per proximal angle (equality constraint in the XML).
FULL_STROKE_TIME: float = 1.57  # (s) time for a digit to travel open -> closed at full command.
# Joint speed at action 1, signed towards closing (rad/s): each digit's range per FULL_STROKE_TIME.
CLOSING_SPEED: tuple[float, ...] = tuple((c - o) / FULL_STROKE_TIME for o, c in zip(PROXIMAL_OPEN, PROXIMAL_CLOSED))
INITIAL_CLOSURE: float = 0.5  # fingers start half closed (SPEC 1).

HAND_BODY: str = "hand"
HAND_FREE_JOINT: str = "hand_free"
HAND_MOCAP_BODY: str = "hand_mocap"
PALM_SITE: str = "palm_centre"
PALM_CAMERA: str = "palm"  # O6's camera: on the palm face, looking along the palm normal (grasp_scene.xml).
OBJECT_MATERIAL: str = "object"
TABLE_MATERIAL: str = "table"

OBJECT_BODY: str = "object"
OBJECT_GEOM: str = "object_geom"
OBJECT_FREE_JOINT: str = "object_free"
OBJECT_RADIUS: float = 0.025  # (m)
OBJECT_HALF_HEIGHT: float = 0.125  # (m) the cylinder is 25 cm tall.
OBJECT_REST_HEIGHT: float = OBJECT_HALF_HEIGHT  # (m) z of the centre of mass standing on the table.

# Where the palm centre ends the approach, in the hand frame relative to the object axis (m): the object
# axis sits 3.8 cm in front of the palm centre and 2 cm towards the fingers, so the palm face stops 3 mm
# short of the cylinder and the fingers and thumb close around it.
GRASP_OFFSET_FORWARD: float = 0.038
GRASP_OFFSET_LATERAL: float = -0.02

PHYSICS_TIMESTEP: float = 0.002  # (s) must match the XML <option timestep>.
CONTROL_TIMESTEP: float = 0.02  # (s) 50 Hz control.
N_SUBSTEPS: int = round(CONTROL_TIMESTEP / PHYSICS_TIMESTEP)

N_HAND_JOINTS: int = len(HAND_JOINTS)
assert N_HAND_JOINTS == 11
assert math.isclose(N_SUBSTEPS * PHYSICS_TIMESTEP, CONTROL_TIMESTEP)
