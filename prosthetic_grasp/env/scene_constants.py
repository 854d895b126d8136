"""Names, sizes and timing of the scene in `assets/scene.xml` (the hand's own are in its declaration,
env/hands.py).

Every name the environment reads from the scene lives here, so a renamed body or joint breaks in one
place. Units: metres, kilograms, seconds, radians.
"""

from __future__ import annotations

import math

HAND_MOCAP_BODY: str = "hand_mocap"

OBJECT_MATERIAL: str = "object"
TABLE_MATERIAL: str = "table"

OBJECT_BODY: str = "object"
OBJECT_GEOM: str = "object_geom"
OBJECT_FREE_JOINT: str = "object_free"
OBJECT_RADIUS: float = 0.025  # (m)
OBJECT_HALF_HEIGHT: float = 0.125  # (m) the cylinder is 25 cm tall.
OBJECT_DENSITY: float = 1000.0  # (kg/m^3) must match the XML's object density (about 0.49 kg).
OBJECT_REST_HEIGHT: float = OBJECT_HALF_HEIGHT  # (m) z of the centre of mass standing on the table.

PHYSICS_TIMESTEP: float = 0.002  # (s) must match the XML <option timestep>.
CONTROL_TIMESTEP: float = 0.02  # (s) 50 Hz control.
N_SUBSTEPS: int = round(CONTROL_TIMESTEP / PHYSICS_TIMESTEP)

assert math.isclose(N_SUBSTEPS * PHYSICS_TIMESTEP, CONTROL_TIMESTEP)
