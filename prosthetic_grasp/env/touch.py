"""Touch: a pressure sensor on each fingertip and the palm, read as a force-sensing resistor reads.

A hand declares its sensor sites in hand.toml (`touch_sites`). A sensor feels what MuJoCo's touch sensor feels
(the normal force of each contact of the site's body whose point lies inside the site's volume, N), except the
hand's contacts with itself: a hand model's links may overlap where a real hand's do not press (the authors'
model has 8 such contacts at rest). Its reading is the response of the Interlink FSR 402 (data sheet
2010-10-26, P/N 30-81794; docs/differences.md): nothing below its actuation force, nothing more above the top of
its range, and its repeatability as noise. Reading the sensors changes nothing in the physics.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

FSR_ACTUATION_FORCE: float = 0.1  # (N) the least force the sensor reads; below it reads 0
FSR_SATURATION_FORCE: float = 10.0  # (N) the top of its force sensitivity range; above it reads this
FSR_REPEATABILITY: float = 0.02  # (x) single part: relative standard deviation of each reading
FSR_PART_TO_PART: float = 0.06  # (x) part to part: relative standard deviation of a sensor's gain, drawn per episode


class TouchSensors:
    """The pressure sensors on a hand's `sites` (in that order) in one compiled model."""

    def __init__(self, model: mujoco.MjModel, sites: Sequence[str], hand_body: int) -> None:
        self.sites = tuple(sites)
        self._model, self._hand = model, hand_body
        self._ids = [model.site(s).id for s in self.sites]
        self._by_body: dict[int, list[int]] = {}
        for k, site in enumerate(self._ids):
            self._by_body.setdefault(int(model.site_bodyid[site]), []).append(k)
        self.gain = np.ones(len(self.sites))  # each sensor's part-to-part gain this episode (new_parts)
        self._wrench = np.zeros(6)

    def __len__(self) -> int:
        return len(self.sites)

    def new_parts(self, rng: np.random.Generator) -> None:
        """Draw each sensor's gain (part-to-part spread, within 3 standard deviations) for the next episode."""
        spread = rng.normal(0.0, FSR_PART_TO_PART, len(self.sites))
        self.gain = 1.0 + np.clip(spread, -3 * FSR_PART_TO_PART, 3 * FSR_PART_TO_PART)

    def contact_forces(self, data: mujoco.MjData) -> np.ndarray:
        """The true normal force on each site now (N), before the sensor's response."""
        m, forces = self._model, np.zeros(len(self.sites))
        if not data.ncon:
            return forces
        contacts = data.contact
        body1, body2 = m.geom_bodyid[contacts.geom1], m.geom_bodyid[contacts.geom2]
        hand1, hand2 = m.body_rootid[body1] == self._hand, m.body_rootid[body2] == self._hand
        for i in np.flatnonzero((hand1 != hand2) & (contacts.efc_address >= 0)).tolist():
            for k in self._by_body.get(int(body1[i] if hand1[i] else body2[i]), ()):
                if self._inside(data, self._ids[k], contacts.pos[i]):
                    mujoco.mj_contactForce(m, data, i, self._wrench)
                    forces[k] += self._wrench[0]
        return forces

    def _inside(self, data: mujoco.MjData, site: int, point: np.ndarray) -> bool:
        """Whether `point` (world frame) lies in the volume of `site`."""
        x, y, z = (point - data.site_xpos[site]) @ data.site_xmat[site].reshape(3, 3)  # in the site's frame
        a, b, c = self._model.site_size[site]
        kind, t = int(self._model.site_type[site]), mujoco.mjtGeom
        if kind == t.mjGEOM_BOX:
            return abs(x) <= a and abs(y) <= b and abs(z) <= c
        if kind == t.mjGEOM_ELLIPSOID:
            return (x / a) ** 2 + (y / b) ** 2 + (z / c) ** 2 <= 1.0
        if kind == t.mjGEOM_CYLINDER:
            return x * x + y * y <= a * a and abs(z) <= b
        if kind == t.mjGEOM_CAPSULE:
            beyond = max(abs(z) - b, 0.0)  # past the end of its axis
            return x * x + y * y + beyond * beyond <= a * a
        return x * x + y * y + z * z <= a * a  # a sphere

    def read(self, data: mujoco.MjData, rng: np.random.Generator) -> np.ndarray:
        """What the sensors report now (N): fsr_response of the contact forces with this episode's gains."""
        return fsr_response(self.contact_forces(data), self.gain, rng)


def fsr_response(force: np.ndarray, gain: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Force-sensing-resistor readings (N) of true normal forces `force` (N): 0 below FSR_ACTUATION_FORCE,
    saturated at FSR_SATURATION_FORCE, times each part's `gain` and a reading's repeatability noise (within 3
    standard deviations)."""
    noise = np.clip(rng.normal(0.0, FSR_REPEATABILITY, force.shape), -3 * FSR_REPEATABILITY, 3 * FSR_REPEATABILITY)
    reading = np.minimum(force, FSR_SATURATION_FORCE) * gain * (1.0 + noise)
    return np.where(force < FSR_ACTUATION_FORCE, 0.0, reading)
