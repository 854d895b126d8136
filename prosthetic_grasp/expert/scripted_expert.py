"""The scripted expert of the paper (II-D, eq. 5): a two-phase proportional closure controller."""

from __future__ import annotations

import csv
import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from prosthetic_grasp.env.hands import HandSpec

EXPERT_PRESETS: dict[str, dict[str, float]] = {
    "paper": {},  # eq. (5) with the paper's values (and close_distance, docs/differences.md)
    # The member of the expert family (experiments/studies/solvability.py) that grasped most recorded reaches
    # of subjects 01-06: open fully, close harder and earlier. 92.8 % on fresh reaches of the held-out
    # subjects 07 and 08 (the paper's values: 59.5 %), and 100 % on the minimum-jerk model (docs/results.md).
    "reach": {"gain": 4.0, "h_open": 0.0, "h_closed": 1.0, "critical_distance": 0.3, "close_distance": 0.12},
    # Eq. (5) with the fingers fully open while approaching: the authors' hand (hand="authors") leaves the
    # cylinder a gap only a few millimetres wider than itself between its open fingers and its opposed thumb,
    # which the paper's h_open = 0.2 closes (docs/results.md, "Two hands").
    "open": {"h_open": 0.0},
}
"""Named parameter sets of `ScriptedExpert` (`ScriptedExpert.preset(name)`, the training option `expert`)."""


@dataclass(frozen=True)
class ScriptedExpert:
    """Open to `h_open` while far, close towards `h_closed` once near (eq. 5).

    It reads only what the environment offers in `info`: the closure h, the normalized hand-object
    distance d (table-plane distance over its value at reset) and the distance itself (m).

    Args:
        gain: K, command per unit of closure error.
        h_open: closure target while approaching.
        h_closed: closure target once near the object.
        critical_distance: d_c; close once d < d_c.
        close_distance: also close once the palm centre is this near the object axis (m). For
            short reaches d stays above d_c at the grasp point, so the paper's rule alone never closes.
        n_actions: 1 for the synergy action, the hand's finger count for per-finger actions (all get the same
            command).
    """

    gain: float = 2.0
    h_open: float = 0.2
    h_closed: float = 0.8
    critical_distance: float = 0.15
    close_distance: float = 0.075
    n_actions: int = 1

    def __post_init__(self) -> None:
        if not self.gain > 0:
            raise ValueError(f"gain must be > 0, got {self.gain}")
        for name in ("h_open", "h_closed"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.critical_distance < 0 or self.close_distance < 0:
            raise ValueError("critical_distance and close_distance must be >= 0")
        if not (isinstance(self.n_actions, int) and self.n_actions >= 1):
            raise ValueError(f"n_actions must be 1 (synergy) or the hand's finger count, got {self.n_actions}")

    @classmethod
    def preset(cls, name: str, n_actions: int = 1) -> ScriptedExpert:
        """The expert of `EXPERT_PRESETS[name]`."""
        if name not in EXPERT_PRESETS:
            raise ValueError(f"unknown expert {name!r}; choose one of {', '.join(EXPERT_PRESETS)}")
        return cls(**EXPERT_PRESETS[name], n_actions=n_actions)

    def is_closing(self, info: Mapping[str, Any]) -> bool:
        """True in the second phase of eq. (5)."""
        return info["normalized_distance"] < self.critical_distance or info["distance"] < self.close_distance

    def act(self, info: Mapping[str, Any]) -> np.ndarray:
        """The command C(h, d) of eq. (5), clipped to [-1, 1]."""
        target = self.h_closed if self.is_closing(info) else self.h_open
        command = float(np.clip(self.gain * (target - info["closure"]), -1.0, 1.0))
        return np.full(self.n_actions, command, dtype=np.float32)

    def __call__(self, obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
        return self.act(info)


FAMILY_GRID: dict[str, tuple[float, ...]] = {
    "gain": (2.0, 4.0),  # K: command per unit of closure error
    "h_open": (0.2, 0.0),  # closure held while approaching (0: fully open)
    "h_closed": (0.8, 1.0),  # closure target once closing
    "critical_distance": (0.15, 0.3, 0.5),  # d_c: close once the normalized distance is below it
    "close_distance": (0.075, 0.12),  # also close once the palm centre is this near the object axis (m)
}
"""The parameterized expert family of the solvability studies (experiments/studies/solvability.py): its
parameters and values; member 0 is the paper's expert (the first value of each)."""

FAMILY: tuple[dict[str, float], ...] = tuple(
    dict(zip(FAMILY_GRID, v)) for v in itertools.product(*FAMILY_GRID.values())
)
"""Every combination: 48 members."""


def member_index(values: dict[str, float]) -> int:
    """The index in FAMILY of the expert with `values` (the paper's values for what it leaves out)."""
    return FAMILY.index({**FAMILY[0], **values})


_SOFT = {"gain": 2.0, "h_open": 0.0, "h_closed": 1.0, "critical_distance": 0.15}  # open, close fully, gently
_FIRM = {"gain": 4.0, "h_open": 0.0, "h_closed": 1.0, "critical_distance": 0.15, "close_distance": 0.12}
OBJECT_MEMBERS: dict[str, dict[str, float]] = {
    "chips_can": {**_SOFT, "close_distance": 0.075},
    "master_chef_can": {**_SOFT, "h_closed": 0.8, "critical_distance": 0.3, "close_distance": 0.075},
    "cracker_box": {**_SOFT, "h_closed": 0.8, "critical_distance": 0.3, "close_distance": 0.12},
    "bleach_cleanser": {**_SOFT, "h_closed": 0.8, "critical_distance": 0.3, "close_distance": 0.12},
    "apple": {**_SOFT, "close_distance": 0.12},
    "lemon": {**_SOFT, "close_distance": 0.12},
    "tennis_ball": {**_SOFT, "close_distance": 0.12},
    "orange": {**_FIRM, "critical_distance": 0.3, "close_distance": 0.075},
    "plum": {**_FIRM, "h_open": 0.2, "critical_distance": 0.3, "close_distance": 0.075},
    "racquetball": {**_FIRM, "h_open": 0.2, "close_distance": 0.075},
    **{name: _FIRM for name in ("sugar_box", "tomato_soup_can", "mustard_bottle", "tuna_fish_can", "pudding_box",
                                "gelatin_box", "potted_meat_can", "banana", "peach", "mug")},
}
"""For each YCB item (env/objects.py), the expert-family member (experiments/studies/solvability.py) that lifted it
most often in `prosthetic-grasp solvable --objects ycb --episodes 30` (seeds 70,000,000-70,000,029,
docs/data/objects/solvable_objects.csv), ties going to the member best over all items (`_FIRM`, 63 %). Measured
when round items were turned to the approach's yaw; on the table rebuilt for them unturned
(docs/data/objects/solvable_round_unturned.csv) each member is still the best on its item (the master chef can's
14 ties all members at 0 %)."""


class MemberPerEpisode:
    """A family member chosen per episode by what `info[key]` names (`members`), else `default`: a demonstrator
    that knows what a prosthesis does not (the item, the recording), for training, not a controller."""

    key: str = ""

    def __init__(self, members: dict[str, ScriptedExpert], default: ScriptedExpert) -> None:
        self.members, self.default = members, default

    @property
    def critical_distance(self) -> float:
        """The largest d_c of its members: below it, every member may be closing."""
        return max(e.critical_distance for e in (self.default, *self.members.values()))

    def expert_for(self, info: Mapping[str, Any]) -> ScriptedExpert:
        """The member that acts on the episode of `info`."""
        return self.members.get(info.get(self.key, ""), self.default)

    def is_closing(self, info: Mapping[str, Any]) -> bool:
        return self.expert_for(info).is_closing(info)

    def act(self, info: Mapping[str, Any]) -> np.ndarray:
        return self.expert_for(info).act(info)

    def __call__(self, obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
        return self.act(info)


class ObjectExpert(MemberPerEpisode):
    """The expert `"object"`: for the item being carried (`info["object"]`), the family member best on it
    (`OBJECT_MEMBERS`); on the paper's cylinder (no `"object"` in info), the paper's expert."""

    key = "object"

    def __init__(self, n_actions: int = 1) -> None:
        members = {name: ScriptedExpert(**v, n_actions=n_actions) for name, v in OBJECT_MEMBERS.items()}
        super().__init__(members, ScriptedExpert(n_actions=n_actions))


ORACLE_TABLE = Path(__file__).parent / "data" / "solvable_reaches.csv"
"""The expert family on each shipped recording (`prosthetic-grasp solvable`, rigid carry, time stretch 2.5; a copy
of docs/data/human-reaches/solvable_reaches.csv): one 0/1 per member of FAMILY."""


class ReachOracleExpert(MemberPerEpisode):
    """The expert `"oracle"`: on a shipped recording (`info["reach"]`), a family member that grasped it in
    `table` (the `reach` expert where it did, else the succeeding member that differs from it in the fewest
    parameters, then the first in FAMILY); on any other reach, or one no member grasped, the `reach` expert.
    Each reach's member is chosen from that reach's row alone."""

    key = "reach"

    def __init__(self, n_actions: int = 1, table: Path = ORACLE_TABLE) -> None:
        base = FAMILY[member_index(EXPERT_PRESETS["reach"])]
        with open(table, newline="") as f:
            rows = list(csv.DictReader(f))

        def differences(m: int) -> tuple[int, int]:
            return sum(FAMILY[m][k] != base[k] for k in base), m

        members = {}
        for row in rows:
            succeeding = [m for m, bit in enumerate(row["successes"]) if bit == "1"]
            if succeeding:
                members[row["reach"]] = ScriptedExpert(**FAMILY[min(succeeding, key=differences)], n_actions=n_actions)
        super().__init__(members, ScriptedExpert(**base, n_actions=n_actions))


MEMBER_PREFIX = "member:"
MEMBERS: tuple[str, ...] = tuple(f"{MEMBER_PREFIX}{i}" for i in range(len(FAMILY)))
"""One member of FAMILY by its index, e.g. member:42 (what `solvable` and human-loso's tables number)."""
EXPERTS: tuple[str, ...] = (*EXPERT_PRESETS, "object", "oracle", *MEMBERS)
"""The names `make_expert` (and the training option `expert`) accept."""


def make_expert(name: str, n_actions: int = 1, hand: HandSpec | None = None) -> ScriptedExpert | MemberPerEpisode:
    """The expert named `name`: a preset of `ScriptedExpert`, `"object"`, the member chosen per item, `"oracle"`,
    the member chosen per shipped recording, or `"member:N"`, member N of FAMILY. `"paper"` on a `hand` whose
    declaration has an `[expert]` table is eq. (5) with that table's values (the authors' hand: fully open while
    approaching), and on a hand that declares none but is slower than the paper's, eq. (5) retimed for it
    (`slower_hand_parameters`); the other presets and the members are the same on every hand."""
    if name == "paper" and hand is not None and hand.expert:
        return ScriptedExpert(**hand.expert_parameters, n_actions=n_actions)
    if name == "paper" and hand is not None and hand.slowdown > 1.0:
        return ScriptedExpert(**slower_hand_parameters(hand.slowdown), n_actions=n_actions)
    if name == "object":
        return ObjectExpert(n_actions=n_actions)
    if name == "oracle":
        return ReachOracleExpert(n_actions=n_actions)
    if name in MEMBERS:
        return ScriptedExpert(**FAMILY[int(name.removeprefix(MEMBER_PREFIX))], n_actions=n_actions)
    if name not in EXPERT_PRESETS:
        raise ValueError(f"unknown expert {name!r}; choose one of {', '.join(EXPERTS)}")
    return ScriptedExpert.preset(name, n_actions=n_actions)


def slower_hand_parameters(slowdown: float) -> dict[str, float]:
    """Eq. (5) for a hand `slowdown` times slower than the paper's (HandSpec.slowdown): it starts closing that many
    times as far out (d_c, at most 1) and commands that many times the gain (the same closing speed for a closure
    error). A hand twice as slow: d_c 0.3, K 4 (0 of 20 episodes with the paper's values, 20 of 20 so)."""
    paper = ScriptedExpert()
    return {"critical_distance": min(1.0, paper.critical_distance * slowdown), "gain": paper.gain * slowdown}


def with_correction(command: np.ndarray, correction: np.ndarray) -> np.ndarray:
    """An expert's `command` plus a learned `correction`, clipped to [-1, 1] (residual learning on the expert,
    the training option `residual`): a correction of zero leaves the expert's command."""
    return np.clip(command + correction, -1.0, 1.0).astype(np.float32)
