"""Run a policy for episodes, collect returns and successes, and write videos and frame strips."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from prosthetic_grasp.experiments.atomic_files import atomic_path

Policy = Callable[[Any, Mapping[str, Any]], np.ndarray]
"""A policy maps (observation, info) to an action; the observation is a vector, or O6's dict of image and sensed."""


@dataclass
class EpisodeRecord:
    """One episode: its return, outcome and, if rendered, its frames."""

    seed: int
    episode_return: float
    success: bool
    length: int
    frames: list[np.ndarray] = field(default_factory=list)
    closure: list[float] = field(default_factory=list)
    normalized_distance: list[float] = field(default_factory=list)
    observations: list[np.ndarray] = field(default_factory=list)  # with record=True: reset's, then each step's
    actions: list[np.ndarray] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    terminations: list[bool] = field(default_factory=list)
    truncations: list[bool] = field(default_factory=list)
    terminated: bool = False  # ended early: the object fell over or dropped below its rest height

    @property
    def outcome(self) -> str:
        """How it ended: one of OUTCOMES."""
        if self.success:
            return "success"
        if self.terminated:
            return "knocked over"
        return "lifted, then dropped" if self.episode_return > 0 else "never lifted"


OUTCOMES: tuple[str, ...] = ("success", "knocked over", "never lifted", "lifted, then dropped")
"""`EpisodeRecord.outcome` values: terminated early counts as knocked over; reward but no success as dropped."""


@dataclass
class RolloutSummary:
    """Aggregate of several episodes."""

    episodes: list[EpisodeRecord]

    @property
    def success_rate(self) -> float:
        return float(np.mean([e.success for e in self.episodes]))

    @property
    def mean_return(self) -> float:
        return float(np.mean([e.episode_return for e in self.episodes]))

    @property
    def max_return(self) -> float:
        return float(np.max([e.episode_return for e in self.episodes]))

    def as_dict(self) -> dict[str, Any]:
        """The JSON fields of `prosthetic-grasp rollout --json`."""
        return {
            "success_rate": self.success_rate,
            "mean_return": self.mean_return,
            "max_return": self.max_return,
            "episodes": len(self.episodes),
        }


def _frame(env: gym.Env) -> np.ndarray:
    """The environment's frame now (render_mode="rgb_array")."""
    return cast(np.ndarray, env.render())


def run_episode(env: gym.Env, policy: Policy, seed: int, render: bool = False, record: bool = False) -> EpisodeRecord:
    """One episode from `reset(seed=seed)` until it terminates or is truncated.

    Args:
        render: keep a frame at reset and after each step.
        record: keep every observation, action, reward and end flag (a demonstration).
    """
    obs, info = env.reset(seed=seed)
    episode = EpisodeRecord(seed=seed, episode_return=0.0, success=False, length=0)
    if render:
        episode.frames.append(_frame(env))
    if record:
        episode.observations.append(obs)
    done = False
    while not done:
        episode.closure.append(info["closure"])
        episode.normalized_distance.append(info["normalized_distance"])
        action = policy(obs, info)
        obs, reward, terminated, truncated, info = env.step(action)
        episode.episode_return += float(reward)
        episode.length += 1
        if render:
            episode.frames.append(_frame(env))
        if record:
            episode.observations.append(obs)
            episode.actions.append(action)
            episode.rewards.append(float(reward))
            episode.terminations.append(bool(terminated))
            episode.truncations.append(bool(truncated))
        done = terminated or truncated
    episode.success = bool(info["is_success"])
    episode.terminated = bool(terminated)
    return episode


def run_episodes(
    env: gym.Env,
    policy: Policy,
    episodes: int,
    seed: int,
    render_episodes: int = 0,
    progress: bool = True,
    description: str = "episodes",
) -> RolloutSummary:
    """`episodes` episodes with seeds seed, seed + 1, ...; the first `render_episodes` keep frames."""
    records = []
    for i in tqdm(range(episodes), desc=description, disable=not progress, leave=False, unit="ep"):
        records.append(run_episode(env, policy, seed + i, render=i < render_episodes))
    return RolloutSummary(records)


def scored_episode(env: gym.Env, policy: Policy, seed: int) -> EpisodeRecord:
    """`run_episode`, where an episode whose physics diverged (PhysicsDivergenceError) is a failure: a record with
    return 0 that ended early, so its outcome is "knocked over", as every study and test of the package counts it."""
    from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError

    try:
        return run_episode(env, policy, seed)
    except PhysicsDivergenceError:
        return EpisodeRecord(seed=seed, episode_return=0.0, success=False, length=0, terminated=True)


def write_video(frames: Sequence[np.ndarray], path: str | Path, fps: int = 50) -> Path:
    """Write frames as MP4 (H.264 via imageio-ffmpeg) or GIF, chosen by the file's extension, atomically."""
    import imageio.v2 as imageio

    path = Path(path)
    if path.suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"video file {str(path)!r} must end in .mp4 or .gif")
    if not frames:
        raise ValueError("no frames to write")
    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".gif":
            imageio.mimsave(tmp, list(frames[::2]), format="GIF", duration=2.0 / fps, loop=0)
        else:
            with imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264", macro_block_size=8) as w:
                for frame in frames:
                    w.append_data(frame)  # type: ignore[attr-defined]  # the FFMPEG writer has it
    return path


def grasp_frame_indices(length: int, approach_steps: int = 150) -> list[int]:
    """Four moments of a grasp like the paper's Fig. 2: approaching, arriving, closed, lifted."""
    picks = [approach_steps // 2, approach_steps - 5, approach_steps + 35, length]
    return [min(max(p, 0), length) for p in picks]


def write_frame_strip(frames: list[np.ndarray], path: str | Path, approach_steps: int = 150) -> Path:
    """Four frames of one episode side by side as a PNG, written atomically."""
    import imageio.v2 as imageio

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"frames file {str(path)!r} must end in .png")
    picks = grasp_frame_indices(len(frames) - 1, approach_steps)
    gap = np.full((frames[0].shape[0], 6, 3), 255, dtype=np.uint8)
    strip = np.concatenate(sum(([frames[i], gap] for i in picks), [])[:-1], axis=1)
    with atomic_path(path) as tmp:
        imageio.imwrite(tmp, strip, format="PNG")
    return path


def find_grasp(
    env: gym.Env, policy: Policy, known: Sequence[EpisodeRecord] = (), seeds: Iterable[int] = ()
) -> EpisodeRecord | None:
    """A successful episode with frames: a rendered one of `known`, else the first success of `known`, then of
    `seeds`, run again rendered; None when none succeeds."""
    rendered = next((e for e in known if e.success and e.frames), None)
    if rendered is not None:
        return rendered
    seed = next((e.seed for e in known if e.success), None)
    if seed is None:
        seed = next((s for s in seeds if run_episode(env, policy, s).success), None)
    return None if seed is None else run_episode(env, policy, seed, render=True)


def check_output_file(flag: str, path: str | Path | None, suffixes: tuple[str, ...]) -> None:
    """ValueError naming `flag` unless `path` is None or ends in one of `suffixes` (before any episode runs)."""
    if path is not None and not str(path).lower().endswith(suffixes):
        raise ValueError(f"{flag} {str(path)!r} must end in {' or '.join(suffixes)}")


def record_rollouts(
    env: gym.Env,
    policy: Policy,
    episodes: int,
    seed: int,
    *,
    video: str | Path | None = None,
    video_episodes: int = 3,
    frames: str | Path | None = None,
    description: str = "episodes",
) -> tuple[RolloutSummary, bool]:
    """`run_episodes`, with the first `video_episodes` written to `video` (.mp4/.gif) and four frames of a
    grasp to `frames` (.png). Returns the summary and whether the frames show a success (False: a failed
    episode, as none succeeded; also False without `frames`)."""
    check_output_file("--video", video, (".mp4", ".gif"))
    check_output_file("--frames", frames, (".png",))
    n_render = min(video_episodes, episodes) if video else 0
    summary = run_episodes(env, policy, episodes, seed, render_episodes=n_render, description=description)
    if video:
        write_video([f for e in summary.episodes[:n_render] for f in e.frames], video, fps=env.metadata["render_fps"])
    shown = False
    if frames:
        grasp = find_grasp(env, policy, summary.episodes)
        shown = grasp is not None
        if grasp is None:
            grasp = next((e for e in summary.episodes if e.frames), None) or run_episode(env, policy, seed, render=True)
        write_frame_strip(grasp.frames, frames)
    return summary, shown


def reach_summary(env: gym.Env) -> dict[str, Any]:
    """For recorded reaches: which reaches (names, or their count above 16) and subjects the episodes drew from."""
    reaches = getattr(env.unwrapped, "reaches", ())
    if not reaches:
        return {}
    return {"reaches": [r.name for r in reaches] if len(reaches) <= 16 else len(reaches),
            "subjects": sorted({r.subject for r in reaches})}  # fmt: skip
