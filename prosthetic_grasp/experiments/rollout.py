"""Run a policy for episodes, collect returns and successes, and write videos and frame strips."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

Policy = Callable[[np.ndarray, Mapping[str, Any]], np.ndarray]
"""A policy maps (observation, info) to an action."""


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


def run_episode(env: gym.Env, policy: Policy, seed: int, render: bool = False) -> EpisodeRecord:
    """One episode from `reset(seed=seed)` until it terminates or is truncated."""
    obs, info = env.reset(seed=seed)
    record = EpisodeRecord(seed=seed, episode_return=0.0, success=False, length=0)
    if render:
        record.frames.append(env.render())
    done = False
    while not done:
        record.closure.append(info["closure"])
        record.normalized_distance.append(info["normalized_distance"])
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        record.episode_return += float(reward)
        record.length += 1
        if render:
            record.frames.append(env.render())
        done = terminated or truncated
    record.success = bool(info["is_success"])
    return record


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


def _atomic_target(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual permissions
    return Path(tmp)


def write_video(frames: list[np.ndarray], path: str | Path, fps: int = 50) -> Path:
    """Write frames as MP4 (H.264 via imageio-ffmpeg) or GIF, chosen by the file's extension, atomically."""
    import imageio.v2 as imageio

    path = Path(path)
    if path.suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"video file {str(path)!r} must end in .mp4 or .gif")
    if not frames:
        raise ValueError("no frames to write")
    tmp = _atomic_target(path)
    try:
        if path.suffix.lower() == ".gif":
            imageio.mimsave(tmp, frames[::2], format="GIF", duration=2.0 / fps, loop=0)
        else:
            with imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264", macro_block_size=8) as w:
                for frame in frames:
                    w.append_data(frame)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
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
    tmp = _atomic_target(path)
    try:
        imageio.imwrite(tmp, strip, format="PNG")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
