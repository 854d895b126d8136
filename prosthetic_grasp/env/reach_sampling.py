"""Where an episode's reach goes and how the human carries the hand there: the start, grasp point and heading, and
the transport (the minimum-jerk model, perturbed by the randomization's draws, or a recorded reach as its user
plays it)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from prosthetic_grasp.env import scene_constants as sc
from prosthetic_grasp.env.hands import HandSpec
from prosthetic_grasp.env.human_reaches import HumanReach
from prosthetic_grasp.env.objects import item_named
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.env.reach_replay import HumanReachTransport, yaw_quat
from prosthetic_grasp.env.transport import (
    DELTA_FRACTION,
    MinimumJerkTransport,
    PathTransport,
    Transport,
    rollout_positions,
    tremor_offsets,
    warp_piece,
)
from prosthetic_grasp.env.user_model import UserReplay

MIN_GRASP_HEIGHT: float = 0.05  # (m) palm centre at the grasp point, at least (palm half height 0.045 m).
_UPRIGHT: np.ndarray = np.array([1.0, 0.0, 0.0, 0.0])  # the identity quaternion: an object resting unturned


def transport_pieces(duration: float) -> tuple[float, float]:
    """Approach T/2 then lift T/3 (SPEC 2), each rounded to whole control steps (s)."""
    dt = sc.CONTROL_TIMESTEP
    return round(duration / 2 / dt) * dt, round(duration / 3 / dt) * dt


def sample_reach(rng: np.random.Generator, options: EnvOptions, hand: HandSpec, clearance: float = 0.0,
                 sideways: float = 0.0, object_height: float = 2 * sc.OBJECT_HALF_HEIGHT,
                 ) -> tuple[np.ndarray, np.ndarray, float]:  # fmt: skip
    """Start, grasp point and hand yaw (rad). `clearance` (m) moves both back (a wider object), `sideways` (m)
    shifts the start only; the grasp height scales with the object's height (m)."""
    r = rng.uniform(*options.start_radius)
    theta = rng.uniform(*options.start_angle)
    grasp_z = rng.uniform(*options.grasp_height)
    # The palm faces the object: hand +x points from the start towards the object's axis.
    yaw = theta + math.pi
    forward = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    lateral = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    # Object at the origin; the palm centre sits behind it and shifted so the object is on the finger side.
    ahead, across = hand.grasp_offset
    side = -across * lateral
    grasp = -(ahead + clearance) * forward + side
    if object_height != 2 * sc.OBJECT_HALF_HEIGHT:
        grasp_z = max(grasp_z * object_height / (2 * sc.OBJECT_HALF_HEIGHT), MIN_GRASP_HEIGHT)
    grasp[2] = grasp_z
    start = -(r + clearance) * forward + side + sideways * lateral
    start[2] = options.start_height
    return start, grasp, yaw


def object_facing(world: dict[str, Any], yaw: float) -> np.ndarray:
    """The object's orientation (quaternion) for a hand approaching at `yaw` (rad). Symmetric about its axis except
    a box, which is turned to face the hand (the identity for the paper). An item of the catalogue with a front: x
    along the approach, then turned by its draw; one without rests unturned, as the paper's cylinder does, so its
    pose and spin in the observation do not depend on the approach."""
    if world.get("object"):
        return yaw_quat(yaw + world["object_turn"]) if item_named(world["object"]).turns else _UPRIGHT
    return yaw_quat(yaw) if world["object_shapes"] == "box" else _UPRIGHT


def recorded_path(options: EnvOptions, reach: HumanReach, grasp_point: np.ndarray, heading: float,
                  ) -> HumanReachTransport | UserReplay:  # fmt: skip
    """A recorded reach replayed through `grasp_point` (m) along `heading` (rad), as `options.user` plays it (the
    replay itself by default)."""
    replay = HumanReachTransport(reach, grasp_point, heading, sc.CONTROL_TIMESTEP, options.time_stretch)
    if options.user == "replay":
        return replay
    o = options
    return UserReplay(replay, o.user, sc.CONTROL_TIMESTEP, o.reaction_time, o.max_wait, o.hurry)


@dataclass
class EpisodeTransport:
    """An episode's transport, its length (control steps), its start pose and the recording it replays (if any)."""

    transport: Transport | HumanReachTransport | UserReplay
    n_steps: int
    start: np.ndarray
    quat: np.ndarray
    reach: HumanReach | None = None


def episode_transport(rng: np.random.Generator, options: EnvOptions, reaches: tuple[HumanReach, ...],
                      world: dict[str, Any], start: np.ndarray, grasp: np.ndarray, yaw: float,
                      ) -> EpisodeTransport:  # fmt: skip
    """The human's path for this episode: one of `reaches` (drawn with `rng`; the grasp point's offset goes into
    `world`) or the minimum-jerk model from `start` through `grasp`, then perturbed by `world`'s draws."""
    quat = yaw_quat(yaw)
    reach = None
    transport: Transport | HumanReachTransport | UserReplay
    if reaches:
        reach = reaches[int(rng.integers(len(reaches)))]
        offset = rng.uniform(-options.plane_offset, options.plane_offset, size=2)
        world["grasp_point_offset"] = [float(v) for v in offset]  # (m) the recorded path's, in info["world"]
        transport = recorded_path(options, reach, grasp + np.array([*offset, 0.0]), yaw)
        start, quat, n_steps = transport.position, transport.quat, transport.n_steps
    else:
        lift_goal = grasp + np.array([0.0, 0.0, options.lift_distance])
        pieces = transport_pieces(world["transport_duration"] or options.transport_duration)
        min_jerk = MinimumJerkTransport(np.array([start, grasp, lift_goal]), pieces, sc.CONTROL_TIMESTEP,
                                        DELTA_FRACTION)  # fmt: skip
        transport, n_steps = min_jerk, min_jerk.n_steps + 1
        if world["speed_profile"] or world["tremor_amplitude"]:
            path = rollout_positions(min_jerk)
            if world["speed_profile"]:
                path = warp_piece(path, round(pieces[0] / sc.CONTROL_TIMESTEP), world["speed_profile"])
            transport = PathTransport(path, np.tile(quat, (len(path), 1)))
    if world["tremor_amplitude"]:
        assert isinstance(transport, PathTransport)  # a path computed in advance, above
        offsets = tremor_offsets(len(transport.positions), sc.CONTROL_TIMESTEP, **world["tremor_amplitude"])
        transport.positions = transport.positions + offsets
        start = transport.positions[0]
    return EpisodeTransport(transport, n_steps, start, quat, reach)


def longest_episode(options: EnvOptions, reaches: tuple[HumanReach, ...], durations: tuple[float, ...]) -> int:
    """The most control steps an episode can take: the longest recording as its user plays it, or the model's
    longest transport (`durations`: the randomization's range of them, s)."""
    if reaches:
        longest = max(reaches, key=lambda r: r.duration)
        return recorded_path(options, longest, np.zeros(3), 0.0).n_steps
    return round(sum(transport_pieces(max([options.transport_duration, *durations]))) / sc.CONTROL_TIMESTEP) + 1
