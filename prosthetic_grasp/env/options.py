"""The environment's settings, each declared once: name, type, default, unit, allowed values and help.

`EnvOptions` is what `ProstheticGraspEnv` is built from; the training config holds one, and the command line
turns its fields into flags (`--obs-set`, `--transport`, ...) for every command that builds an environment.
A new option (a carry, an object, a hand) is one field here, read where the environment uses it.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, fields
from functools import cache
from typing import Any

from prosthetic_grasp.env.carry import CARRIES, ArmImpedance
from prosthetic_grasp.env.catalogue import CatalogueItem
from prosthetic_grasp.env.finger_speed import SLOWEST, ClosingTimeError, closing_time_check
from prosthetic_grasp.env.hands import HandError, load_hand
from prosthetic_grasp.env.hold_walk import SUCCESS_DEFINITIONS
from prosthetic_grasp.env.human_reaches import HumanReach, ReachDataError, load_reaches, select_reaches
from prosthetic_grasp.env.objects import item_named, object_draw, parse_objects
from prosthetic_grasp.env.observations import EXTRA_ELEMENTS, IMAGE_CHANNELS, OBS_SET_NAMES, PIXEL_OBS_SETS
from prosthetic_grasp.env.randomization import DomainRandomization
from prosthetic_grasp.env.reach_replay import DEFAULT_TIME_STRETCH
from prosthetic_grasp.env.settings import SettingError, check_settings, checked_value, declared_kinds, option
from prosthetic_grasp.env.user_model import HURRY, MAX_WAIT, REACTION_TIME, USERS

ACTION_MODES: tuple[str, ...] = ("synergy", "fingers")
TRANSPORTS: tuple[str, ...] = ("min_jerk", "human")
REACH_SELECTION: tuple[str, ...] = ("reaches", "subjects", "start_styles", "reach_ids")
"""Options that choose recorded reaches: they need transport='human'."""
USER_OPTIONS: dict[str, str] = {"reaction_time": "waits", "max_wait": "waits", "hurry": "hurried"}
"""Options of a user model, and the model each belongs to."""
ARM_IMPEDANCE: tuple[str, ...] = (
    "carry_stiffness", "carry_damping", "carry_mass", "carry_rot_stiffness", "carry_rot_damping",
    "carry_rot_inertia", "carry_force_limit", "carry_torque_limit",
)  # fmt: skip
"""Options of the compliant carry (ArmImpedance's fields, prefixed): they need carry='compliant'."""
OBJECT_RANDOMIZATION: tuple[str, ...] = ("object_radius", "object_height", "object_mass", "object_friction",
                                         "object_shapes")  # fmt: skip
"""Randomization options of the object: the catalogue (`objects`) sets them itself."""
MIN_JERK_ONLY: tuple[str, ...] = ("transport_duration", "speed_profile", "lateral_offset")
"""Randomization options of the minimum-jerk model; a recorded reach brings its own."""
OBSERVATION_LAYOUT: tuple[str, ...] = ("obs_set", "obs_extra", "object_size_error", "obs_history", "obs_history_step")
"""Options that shape only the policy's state observation, not the world (the scripted experts read their own)."""
POLICY_INPUT: tuple[str, ...] = tuple(name for name in OBSERVATION_LAYOUT if name != "object_size_error")
"""Options that set what a trained policy takes in: fixed for its run (`for_run`). The size estimate's error is
the world's, not the input's: a policy may be tested with another."""


WORLDS: dict[str, dict[str, Any]] = {
    "paper": {},
    # A prosthesis on real people's reaches (docs/differences.md, "The prosthesis world"): the recorded reaches, a
    # commercial hand's closing time (i-limb Quantum, Vincent Evolution 2: 0.8 s), touch on the fingertips and
    # the palm, a user who waits for the grip, and the compliant carry, which the closing-time map favours.
    "prosthesis": dict(transport="human", closing_time=0.8, obs_extra="touch", user="waits", carry="compliant"),
}
"""Named worlds (`--world NAME`): environment options set together; flags given beside one go on top."""


class EnvOptionError(SettingError):
    """An environment option that cannot work, in one line naming the option, the value and what is allowed.

    `option` is the name of the option at fault, when there is one (the command line names its flag).
    """

    def __init__(self, message: str, option: str | None = None) -> None:
        super().__init__(message, option)
        self.option = option


@dataclass(frozen=True)
class EnvOptions:
    """Every setting of the grasping world (the defaults are the paper's)."""

    obs_set: str = option(
        "O0", "observation set (paper Table III; O6: the palm camera and the hand's own sensing)",
        choices=OBS_SET_NAMES,
    )  # fmt: skip
    obs_extra: str = option(
        "", "state sets: elements beyond the paper's appended to the set, joined by commas: object_size (the "
        "object's extent from its centre towards the hand and its height, m: a palm camera's estimate), touch (a "
        "pressure sensor's reading on each of the hand's touch sites, N: fingertips and palm); empty: none",
    )  # fmt: skip
    object_size_error: float = option(
        0.0, "obs_extra object_size as an estimate: the standard deviation of its relative error, drawn once an "
        "episode for each of its two numbers (0: exact)", unit="x", bounds=(0.0, 0.3),
    )  # fmt: skip
    obs_history: int = option(
        1, "state sets: the observation holds this many frames of the set, newest first, obs_history_step control "
        "steps apart (1: the present only, the paper); a policy then sees how the reach has moved", bounds=(1, 16),
    )  # fmt: skip
    obs_history_step: int = option(
        1, "state sets with obs_history > 1: control steps (20 ms each) between two frames of the history",
        bounds=(1, 50),
    )  # fmt: skip
    action_mode: str = option("synergy", "synergy (one command, the paper) or fingers (five)", choices=ACTION_MODES)
    hand: str = option(
        "ours", "the hand: ours (the project's, the default), authors (the paper authors' model) or a path to a "
        "hand declaration (hand.toml, docs/hands.md)",
    )  # fmt: skip
    transport: str = option(
        "min_jerk", "how the human carries the hand: min_jerk (the paper's model) or human (recorded reaches)",
        choices=TRANSPORTS,
    )  # fmt: skip
    reaches: str = option("", "human transport: a directory of recordings (empty: the 512 shipped with the package)")
    subjects: str = option("", "human transport: comma-separated subjects a reset may draw, e.g. 01,02 (empty: all)")
    start_styles: str = option("", "human transport: comma-separated start styles, e.g. fl,nr (empty: all)")
    reach_ids: str = option("", "human transport: comma-separated recording names, e.g. 01_fl_01 (empty: all)")
    time_stretch: float = option(
        DEFAULT_TIME_STRETCH, "human transport: recorded time is stretched by this factor so the fingers keep up",
        unit="x", positive=True,
    )  # fmt: skip
    plane_offset: float = option(
        0.01, "human transport: grasp point offset U(-v, v) in x and y", unit="m", bounds=(0.0, 0.1)
    )
    closing_time: float | None = option(
        None, "how long the fingers take open -> closed at full command (None: the hand's own full_stroke_time, "
        "1.57 s for ours); commercial hands close in 0.37-1.0 s (docs/differences.md); the drive is retimed, "
        "the grip force kept", unit="s", positive=True,
    )  # fmt: skip
    user: str = option(
        "replay", "human transport: the user carrying the hand: replay (the recording's own schedule, whatever the "
        "hand does), waits (slows to a stop where the recording lifts, and lifts once the hand holds the object "
        "plus a reaction time, or after max_wait) or hurried (plays the recording faster by `hurry` from its "
        "reached phase on); docs/differences.md", choices=USERS,
    )  # fmt: skip
    reaction_time: float = option(
        REACTION_TIME, "user waits: from the hand's grip to the lift, a visual reaction time (Woods et al. 2015)",
        unit="s", bounds=(0.0, 5.0),
    )  # fmt: skip
    max_wait: float = option(
        MAX_WAIT, "user waits: the longest the user holds still for a grip before lifting anyway", unit="s",
        bounds=(0.0, 30.0),
    )  # fmt: skip
    hurry: float = option(
        HURRY, "user hurried: the recording from its reached phase on plays this many times faster", unit="x",
        bounds=(1.0, 5.0),
    )  # fmt: skip
    carry: str = option(
        "rigid", "how the arm holds the hand: rigid (the paper's weld) or compliant (a human arm's impedance about "
        "the wrist pose, so an object in the way slows and deflects the hand; docs/differences.md)",
        choices=CARRIES,
    )  # fmt: skip
    carry_stiffness: float = option(300.0, "compliant carry: translational stiffness", unit="N/m", positive=True)
    carry_damping: float = option(15.0, "compliant carry: translational damping", unit="N s/m", positive=True)
    carry_mass: float = option(1.5, "compliant carry: the arm's effective mass at the hand", unit="kg", positive=True)
    carry_rot_stiffness: float = option(15.0, "compliant carry: rotational stiffness", unit="N m/rad", positive=True)
    carry_rot_damping: float = option(0.5, "compliant carry: rotational damping", unit="N m s/rad", positive=True)
    carry_rot_inertia: float = option(
        0.05, "compliant carry: the arm's rotational inertia at the hand", unit="kg m^2", positive=True
    )
    carry_force_limit: float = option(
        30.0, "compliant carry: the most force the arm applies to correct an error", unit="N", positive=True
    )
    carry_torque_limit: float = option(
        5.0, "compliant carry: the most torque the arm applies to correct an error", unit="N m", positive=True
    )
    objects: str = option(
        "", "objects of daily life: empty (the paper's cylinder), ycb (every YCB item of the catalogue) or names "
        "joined by commas, e.g. tomato_soup_can,mug or ycb,paper_cylinder (prosthetic-grasp objects lists them); "
        "one is drawn at each reset, uniformly or by weights NAME:K (ycb,paper_cylinder:5 draws the cylinder 5 "
        "times as often as each YCB item); a lab's own items: a catalogue file PATH.toml among them (every item "
        "of the file; docs/objects.md, checked by prosthetic-grasp objects --check PATH)",
    )  # fmt: skip
    randomization: str = option(
        "", 'domain randomization: empty (off, the paper), a preset (moderate) or JSON {"object_mass": [0.2, 1]}'
    )
    lift_threshold: float = option(
        0.125, "reward while the object's centre of mass is this far above rest (SPEC 3)", unit="m", positive=True
    )
    drop_tolerance: float = option(
        0.005, "the episode ends when the object drops this far below rest", unit="m", positive=True
    )
    success: str = option(
        "lift", "what counts as a grasp: lift (the paper's: the object still lifted when the lift ends) or hold (then "
        "the wrist bounces as a walking person carries it, 3.1 cm peak to peak at 1.7 steps/s for 4 steps, and the "
        "object must still be lifted at the end; docs/differences.md)", choices=SUCCESS_DEFINITIONS,
    )  # fmt: skip
    transport_duration: float = option(
        6.0, "minimum-jerk reach's total time T: approach T/2, lift T/3", unit="s", positive=True
    )
    lift_distance: float = option(0.20, "how far the human lifts the hand after the grasp", unit="m", positive=True)
    start_radius: tuple[float, float] = option(
        (0.20, 0.45), "palm centre's start distance from the object, drawn uniformly", unit="m", bounds=(0.15, 2.0)
    )
    start_angle: tuple[float, float] = option(
        (math.pi / 14, math.pi / 7), "start direction's polar angle, drawn uniformly", unit="rad",
        bounds=(-math.pi, math.pi),
    )  # fmt: skip
    start_height: float = option(0.10, "palm centre's start height above the table", unit="m", bounds=(0.06, 1.0))
    grasp_height: tuple[float, float] = option(
        (0.08, 0.12), "grasp point's height above the table, drawn uniformly", unit="m", bounds=(0.07, 0.2)
    )

    image_size: int = option(64, "O6: the palm camera's image is this many pixels square", unit="px", bounds=(8, 512))
    image_channels: str = option(
        "rgb", "O6: what the palm camera gives: rgb, depth or rgbd (colour and depth)", choices=tuple(IMAGE_CHANNELS)
    )

    def __post_init__(self) -> None:
        given: Any = self.randomization  # a DomainRandomization or a dict is kept as its JSON text
        if isinstance(given, DomainRandomization):
            given = {k: getattr(given, k) for k in given.enabled}
        if isinstance(given, dict):
            object.__setattr__(self, "randomization", json.dumps(given) if given else "")
        try:
            check_settings(self)
        except SettingError as exc:
            raise EnvOptionError(str(exc), option=exc.name) from None
        if self.transport != "human":
            given = [name for name in REACH_SELECTION if getattr(self, name)]
            if given:
                raise EnvOptionError(f"{given[0]} needs transport='human' (got {given[0]}={getattr(self, given[0])!r})",
                                     option=given[0])  # fmt: skip
        if self.user != "replay" and self.transport != "human":
            raise EnvOptionError(f"user={self.user!r} plays a recorded reach: it needs transport='human' (got "
                                 f"transport={self.transport!r})", option="user")  # fmt: skip
        for name, user in USER_OPTIONS.items():
            if getattr(self, name) != FIELDS[name].default and self.user != user:
                raise EnvOptionError(f"{name} needs user={user!r} (got user={self.user!r})", option=name)
        if self.obs_history > 1 and self.obs_set in PIXEL_OBS_SETS:
            raise EnvOptionError(f"obs_history={self.obs_history} stacks a state set's frames; obs_set={self.obs_set} "
                                 "is the palm camera: use a state set (O0-O5) or obs_history=1", option="obs_history")
        unknown = [e for e in self.extra_elements() if e not in EXTRA_ELEMENTS]
        if unknown:
            raise EnvOptionError(f"unknown obs_extra element {unknown[0]!r}; choose from {', '.join(EXTRA_ELEMENTS)}",
                                 option="obs_extra")  # fmt: skip
        if len(set(self.extra_elements())) != len(self.extra_elements()):
            raise EnvOptionError(f"obs_extra={self.obs_extra!r} names an element twice", option="obs_extra")
        if self.obs_extra and self.obs_set in PIXEL_OBS_SETS:
            raise EnvOptionError(f"obs_extra={self.obs_extra!r} extends a state set; obs_set={self.obs_set} is the "
                                 "palm camera: use a state set (O0-O5) or leave obs_extra empty", option="obs_extra")
        if self.object_size_error and "object_size" not in self.extra_elements():
            raise EnvOptionError(f"object_size_error={self.object_size_error:g} blurs obs_extra object_size: add "
                                 "--obs-extra object_size, or leave object_size_error at 0", option="object_size_error")
        if self.obs_history == 1 and self.obs_history_step != 1:
            raise EnvOptionError(f"obs_history_step={self.obs_history_step} needs obs_history > 1 (got 1)",
                                 option="obs_history_step")  # fmt: skip
        if self.carry != "compliant":
            changed = [f.name for f in fields(self) if f.name in ARM_IMPEDANCE and getattr(self, f.name) != f.default]
            if changed:
                raise EnvOptionError(f"{changed[0]} needs carry='compliant' (got carry={self.carry!r})",
                                     option=changed[0])  # fmt: skip
        try:
            parse_objects(self.objects)
        except ValueError as exc:
            raise EnvOptionError(str(exc), option="objects") from None
        try:
            hand = load_hand(self.hand)
        except HandError as exc:
            raise EnvOptionError(str(exc), option="hand") from None
        if "touch" in self.extra_elements() and not hand.touch_sites:
            raise EnvOptionError(f"obs_extra touch reads pressure sensors; hand {self.hand!r} declares no touch_sites "
                                 "in its hand.toml (docs/hands.md): declare them or drop touch", option="obs_extra")
        if self.closing_time is not None:
            if self.closing_time > SLOWEST:
                raise EnvOptionError(f"closing_time={self.closing_time:g} s: choose at most {SLOWEST:g} s",
                                     option="closing_time")  # fmt: skip
            try:
                closing_time_check(self.hand, self.closing_time)
            except ClosingTimeError as exc:
                raise EnvOptionError(str(exc), option="closing_time") from None
        randomization = self.domain_randomization()
        shaping = [name for name in OBJECT_RANDOMIZATION if name in randomization.enabled]
        if self.objects and shaping:
            raise EnvOptionError(f"objects={self.objects!r} and randomization of {shaping[0]} cannot be combined: the "
                                 "catalogue sets each item's size, mass and friction; drop one", option="objects")
        if self.transport == "human" and set(MIN_JERK_ONLY) & set(randomization.enabled):
            raise EnvOptionError(f"randomization of {', '.join(MIN_JERK_ONLY)} needs transport='min_jerk'")

    # ------------------------------------------------------------------------------------------
    def replace(self, **changes: Any) -> EnvOptions:
        """A copy with `changes` (option names; unknown ones are refused in one line)."""
        _refuse_unknown(changes)
        return dataclasses.replace(self, **changes)

    def override(self, **given: Any) -> EnvOptions:
        """A copy with the options a user gave on top (e.g. flags over a run's own); a switch away from
        transport='human' drops the run's reach selection unless the selection was given too."""
        changes = dict(given)
        if changes.get("transport", self.transport) != "human":
            changes.update({name: "" for name in REACH_SELECTION if name not in changes})
        return self.replace(**changes)

    def for_run(self, **given: Any) -> EnvOptions:
        """`override` for a trained policy's world (`self`): the same, except that another hand is refused,
        since a policy's observations and actions belong to the hand it was trained on."""
        hand = given.get("hand", self.hand)
        if hand != self.hand:
            raise EnvOptionError(f"this policy was trained on hand {self.hand!r} and cannot drive hand {hand!r}; "
                                 f"leave out hand or train one on {hand!r}", option="hand")  # fmt: skip
        for name in POLICY_INPUT:
            if name in given and _canonical(name, given[name]) != getattr(self, name):
                raise EnvOptionError(f"{name}={given[name]!r}: this policy observes {name}={getattr(self, name)!r} "
                                     f"and takes nothing else; leave it out or train one with it", option=name)
        return self.override(**given)

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None) -> EnvOptions:
        """From a mapping of option -> value (a saved config's `env`); missing options keep their defaults."""
        values = dict(values or {})
        _refuse_unknown(values)
        return cls(**values)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: ranges as [low, high] lists."""
        return {f.name: list(v) if isinstance(v := getattr(self, f.name), tuple) else v for f in fields(self)}

    def n_actions(self) -> int:
        """The action's size: 1 for the synergy, one per finger of the hand otherwise."""
        return 1 if self.action_mode == "synergy" else load_hand(self.hand).n_fingers

    def extra_elements(self) -> tuple[str, ...]:
        """The `obs_extra` elements, in order."""
        return tuple(e.strip() for e in self.obs_extra.split(",") if e.strip())

    def domain_randomization(self) -> DomainRandomization:
        """The parsed `randomization` option."""
        return _parse_randomization(self.randomization)

    def arm_impedance(self) -> ArmImpedance | None:
        """The compliant carry's arm, or None for the rigid carry."""
        if self.carry != "compliant":
            return None
        return ArmImpedance(**{name.removeprefix("carry_"): getattr(self, name) for name in ARM_IMPEDANCE})

    def catalogue(self) -> tuple[CatalogueItem, ...]:
        """The items a reset may draw, each once (empty: the paper's cylinder)."""
        return tuple(item_named(name) for name in parse_objects(self.objects))

    def object_draw(self) -> tuple[CatalogueItem, ...]:
        """The items a reset draws from uniformly: each repeated by its weight (`NAME:K`), catalogue() when none
        is weighted."""
        return tuple(item_named(name) for name, weight in object_draw(self.objects) for _ in range(weight))

    def human_reaches(self) -> tuple[HumanReach, ...]:
        """The recorded reaches a reset may draw (empty for the minimum-jerk model)."""
        if self.transport != "human":
            return ()
        try:
            return select_reaches(load_reaches(self.reaches or None), self.subjects, self.start_styles,
                                  self.reach_ids)  # fmt: skip
        except ReachDataError as exc:
            raise EnvOptionError(str(exc)) from None


OPTION_NAMES: tuple[str, ...] = tuple(f.name for f in fields(EnvOptions))


FIELDS: dict[str, dataclasses.Field] = {f.name: f for f in fields(EnvOptions)}


def _refuse_unknown(values: dict[str, Any]) -> None:
    unknown = sorted(set(values) - set(OPTION_NAMES))
    if unknown:
        raise EnvOptionError(f"unknown environment option {unknown[0]!r}; choose from {', '.join(OPTION_NAMES)}")


@cache
def _parse_randomization(text: str) -> DomainRandomization:
    try:
        return DomainRandomization.parse(text)
    except ValueError as exc:
        raise EnvOptionError(str(exc)) from None


def _canonical(name: str, value: Any) -> Any:
    """`value` of option `name` in its canonical form (settings.checked_value), or EnvOptionError."""
    kind, optional = declared_kinds(EnvOptions)[name]
    try:
        return checked_value(name, value, kind, optional, FIELDS[name].metadata)
    except SettingError as exc:
        raise EnvOptionError(str(exc), option=name) from None
