"""Expert demonstrations as Minari datasets: record them, and read them back into the expert buffer D'.

A dataset is written under OUT/<namespace>/<name>/ (Minari's layout) with the expert's success rate, the
episode seeds and the environment options in its metadata; `prosthetic-grasp train --expert-dataset PATH`
then fills D' from it instead of running the expert live.
"""

from __future__ import annotations

import json
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from prosthetic_grasp import ENV_ID
from prosthetic_grasp.env.hands import load_hand
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.rollout import run_episode
from prosthetic_grasp.expert.scripted_expert import make_expert

NAMESPACE = "prosthetic-grasp"
METADATA_FILE = "data/metadata.json"  # inside a dataset's folder


@contextmanager
def _datasets_root(root: Path):
    """Point Minari at `root` for the duration (it reads the root from an environment variable)."""
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = before


def dataset_name(env_options: EnvOptions) -> str:
    """`expert-<obs set>[-<action mode>][-human]-v0`."""
    parts = ["expert", env_options.obs_set]
    if env_options.action_mode != "synergy":
        parts.append(env_options.action_mode)
    if env_options.transport != "min_jerk":
        parts.append(env_options.transport)
    return "-".join(parts) + "-v0"


def record_demos(out: str | Path, episodes: int, seed: int, env_options: EnvOptions, progress: bool = True) -> Path:
    """Run the scripted expert for `episodes` episodes (seeds seed, seed + 1, ...) into a Minari dataset."""
    import minari

    out = Path(out).resolve()
    name = dataset_name(env_options)
    dataset_id = f"{NAMESPACE}/{name}"
    path = out / NAMESPACE / name
    if path.exists():
        raise FileExistsError(f"{path} already holds a dataset; choose another --out or remove it")
    kwargs = env_options.as_dict()
    from minari.data_collector.episode_buffer import EpisodeBuffer

    env = gym.make(ENV_ID, **kwargs)
    expert = make_expert("paper", int(np.prod(env.action_space.shape or (1,))), load_hand(env_options.hand))
    buffers, successes = [], []
    for i in tqdm(range(episodes), desc="expert demos", unit="ep", disable=not progress):
        e = run_episode(env, expert, seed + i, record=True)
        successes.append(e.success)
        buffers.append(EpisodeBuffer(id=i, seed=seed + i, observations=np.array(e.observations),
                                     actions=np.array(e.actions), rewards=e.rewards, terminations=e.terminations,
                                     truncations=e.truncations))  # fmt: skip
    success_rate = float(np.mean(successes))
    with _datasets_root(out):
        dataset = minari.create_dataset_from_buffers(
            dataset_id=dataset_id,
            buffer=buffers,
            env=env,
            eval_env=env.spec,
            algorithm_name="scripted expert (paper eq. 5)",
            author="prosthetic-grasp",
            description=f"{episodes} episodes of the scripted expert on {ENV_ID} ({json.dumps(kwargs)}); "
            f"success rate {success_rate:.3f}; episode i used reset(seed={seed} + i).",
            data_format="hdf5",
        )
        dataset.storage.update_metadata({
            "expert_success_rate": success_rate,
            "episode_seeds": [seed, seed + episodes - 1],
            "episode_successes": json.dumps(successes),
            "env_options": json.dumps(kwargs),
        })  # fmt: skip
    env.close()
    return path


def open_dataset(path: str | Path):
    """A Minari dataset from its folder (OUT/<namespace>/<name>) or from an OUT holding exactly one."""
    import minari

    path = Path(path).resolve()
    if not (path / METADATA_FILE).exists():
        found = sorted(p.parent.parent for p in path.glob(f"*/*/{METADATA_FILE}"))
        if len(found) != 1:
            raise ValueError(f"{path}: expected one Minari dataset (a folder with {METADATA_FILE}), found {len(found)}")
        path = found[0]
    root, dataset_id = path.parent.parent, f"{path.parent.name}/{path.name}"
    with _datasets_root(root):
        return minari.load_dataset(dataset_id)


def demo_transitions(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Every transition of a dataset as arrays obs, action, reward, next_obs, terminated; and its metadata."""
    dataset = open_dataset(path)
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("obs", "action", "reward", "next_obs", "terminated")}
    for episode in dataset.iterate_episodes():
        parts["obs"].append(episode.observations[:-1])
        parts["next_obs"].append(episode.observations[1:])
        parts["action"].append(np.asarray(episode.actions).reshape(len(episode.rewards), -1))
        parts["reward"].append(episode.rewards)
        parts["terminated"].append(episode.terminations)
    arrays = {k: np.concatenate(v) for k, v in parts.items()}
    return arrays, dict(dataset.storage.metadata)
