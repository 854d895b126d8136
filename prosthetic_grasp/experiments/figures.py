"""The paper's figures of one policy: Fig. 2 (four frames of a grasp; one lifted frame per object of daily life)
and Fig. 3 (closure against distance)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.objects import one_item
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.rollout import Policy, find_grasp, run_episodes, write_frame_strip
from prosthetic_grasp.expert.scripted_expert import make_expert

FIGURES: tuple[str, ...] = ("frames", "state-space")
GRASP_TRIES = 20
"""Episodes `grasp_frames_figure` tries for a successful grasp."""


class NoGraspError(RuntimeError):
    """The policy succeeded in none of the episodes tried: there is no grasp to show."""


def grasp_frames_figure(policy: Policy, options: EnvOptions, seed: int, out: Path, camera: str = "overview") -> Path:
    """Fig. 2: four frames of the first successful episode among seeds seed .. seed + 19 (only it rendered),
    seen by `camera` (a camera of the scene: overview, top, palm)."""
    env = ProstheticGraspEnv(options, render_mode="rgb_array", camera=camera)
    try:
        grasp = find_grasp(env, policy, seeds=range(seed, seed + GRASP_TRIES))
    finally:
        env.close()
    if grasp is None:
        raise NoGraspError(f"the policy succeeded in none of {GRASP_TRIES} episodes: no grasp to show")
    return write_frame_strip(grasp.frames, out)


def object_frames_figure(policy: Policy, options: EnvOptions, seed: int, out: Path, camera: str = "overview",
                         title: str = "") -> Path:  # fmt: skip
    """Fig. 2 for the objects of daily life: for each item of `options.objects`, the last frame (lifted) of the
    policy's first success among seeds seed .. seed + 19 with that item, or a blank tile where none succeeds."""
    tiles: list[tuple[np.ndarray | None, str]] = []
    for item in options.catalogue():
        env = ProstheticGraspEnv(options.replace(objects=one_item(options.objects, item.name)), render_mode="rgb_array",
                                 camera=camera)  # fmt: skip
        try:
            grasp = find_grasp(env, policy, seeds=range(seed, seed + GRASP_TRIES))
        finally:
            env.close()
        if grasp is None:
            tiles.append((None, f"{item.name}\n(no success in {GRASP_TRIES} episodes)"))
        else:
            tiles.append((grasp.frames[-1], f"{item.name}\n(seed {grasp.seed})"))
    from prosthetic_grasp.experiments.plots import tiles_png  # matplotlib: 0.7 s; `figure --help` lists FIGURES

    tiles_png(tiles, out, title=title or "Each item lifted (the last frame of the first success)")
    return out


def state_space_figure(policy: Policy, options: EnvOptions, episodes: int, seed: int, out: Path, title: str) -> Path:
    """Fig. 3: closure h against normalized distance d of the expert's and the policy's episodes (same seeds)."""
    env = ProstheticGraspEnv(options)
    expert = make_expert("paper", env.action_space.shape[0], env.hand)
    groups = {
        "expert": run_episodes(env, expert, episodes, seed, description="expert").episodes,
        "learned": run_episodes(env, policy, episodes, seed, description="learned").episodes,
    }
    env.close()
    from prosthetic_grasp.experiments.plots import state_space_png  # matplotlib, only when drawing

    state_space_png(groups, out, title=title)
    return out
