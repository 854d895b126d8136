"""Training configuration: one dataclass, named presets, and validation with one-line errors."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import textwrap
from dataclasses import dataclass, fields
from functools import cache
from typing import Any

from prosthetic_grasp.env.grasp_env import ACTION_MODES, TRANSPORTS
from prosthetic_grasp.env.human_reaches import ReachDataError, load_reaches, select_reaches
from prosthetic_grasp.env.observations import OBS_SETS
from prosthetic_grasp.env.randomization import DomainRandomization
from prosthetic_grasp.system_info import bf16_supported


class ConfigError(ValueError):
    """A configuration mistake, reported in one line naming the field, the value and what is allowed."""


@dataclass
class TrainConfig:
    """Everything a training run needs; saved as `config.json` in the run directory."""

    preset: str = "paper"
    """named starting point: paper (Table II, the paper's algorithm) or fast (beyond the paper)"""
    seed: int = 0
    """seed of networks, replay sampling and environments"""
    obs_set: str = "O0"
    """observation set O0..O5 (paper Table III)"""
    action_mode: str = "synergy"
    """synergy (one command, the paper) or fingers (five)"""
    transport: str = "min_jerk"
    """how the human carries the hand: min_jerk (the paper's model) or human (recorded reaches)"""
    reaches: str = ""
    """human transport: a directory of recordings (empty: the 512 shipped with the package)"""
    subjects: str = ""
    """human transport: comma-separated subjects a reset may draw, e.g. 01,02 (empty: all)"""
    start_styles: str = ""
    """human transport: comma-separated start styles, e.g. fl,nr (empty: all)"""
    reach_ids: str = ""
    """human transport: comma-separated recording names, e.g. 01_fl_01 (empty: all)"""
    time_stretch: float = 2.5
    """human transport: recorded time is stretched by this factor so the fingers can keep up"""
    plane_offset: float = 0.01
    """human transport: grasp point offset U(-v, v) in x and y (m)"""
    randomization: str = ""
    """domain randomization: empty (off, the paper), a preset (moderate) or JSON {"object_mass": [0.2, 1]}"""
    beta: float = 0.3
    """demo-use ratio: floor(beta M) of each minibatch comes from the expert buffer"""
    expert_dataset: str = ""
    """fill the expert buffer from this Minari dataset ('prosthetic-grasp demos') instead of live expert steps"""
    episodes: int | None = 500
    """budget in agent episodes (used unless frames is set)"""
    frames: int | None = None
    """budget in agent frames (environment steps of the policy); overrides episodes"""
    lr: float = 3e-4
    """learning rate of V, Q and the policy (Adam)"""
    buffer_size: int = 1_000_000
    """capacity of each replay buffer, D and D'"""
    batch_size: int = 128
    """minibatch size M"""
    tau: float = 0.01
    """Polyak coefficient of the target value network"""
    gamma: float = 0.99
    """discount factor"""
    reward_scale: float = 5.0
    """rewards are multiplied by this (the entropy temperature folded into the reward, alpha = 1/scale)"""
    normalize_obs: bool = True
    """normalize observations by running mean and std, clipped at 5 (the authors' implementation)"""
    twin_q: bool = False
    """two Q networks with clipped double-Q (modern SAC; off in the paper)"""
    learn_alpha: bool = False
    """learn the entropy temperature towards target_entropy (modern SAC; off in the paper)"""
    target_entropy: float = -1.0
    """target entropy per action dimension, when learn_alpha is on"""
    fused_update: bool = True
    """stacked networks with hand-derived gradients: the same maths as the plain update, faster"""
    critic_layer_norm: bool = False
    """LayerNorm in the hidden layers of V and Q (as in RLPD; off in the paper)"""
    bc_weight: float = 0.0
    """behaviour cloning of the batch's expert samples where Q prefers the expert (Q-filter); 0 = off"""
    expert_starts: float = 0.0
    """probability that the expert leads an agent episode's approach (into D') before the agent takes over"""
    bf16: bool = False
    """bfloat16 matrix products in the hidden layers (needs a CPU with AVX512-BF16 or AMX)"""
    hidden: int = 256
    """units per hidden layer"""
    layers: int = 2
    """hidden layers per network"""
    policy_steps: int = 1
    """environment steps with the policy into D per iteration"""
    expert_steps: int = 1
    """environment steps with the expert into D' per iteration"""
    gradient_steps: int = 1
    """gradient steps per iteration"""
    learning_starts: int = 1000
    """agent frames collected before the first gradient step"""
    epoch_frames: int = 1000
    """frames per epoch (paper: 1000)"""
    test_every_epochs: int = 10
    """test the policy every this many epochs (paper: 10)"""
    test_episodes: int = 10
    """episodes per test, with the policy's mean action (paper: 10)"""
    checkpoint_every_epochs: int = 10
    """write a checkpoint every this many epochs"""
    keep_checkpoints: int = 3
    """how many of the newest checkpoints to keep"""
    torch_threads: int = 1
    """PyTorch CPU threads (1 is fastest for these small networks on 2 cores)"""

    def budget_frames(self) -> int | None:
        """The frame budget, or None when the budget is in episodes."""
        return self.frames

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


TRANSPORT_FIELDS: tuple[str, ...] = (
    "transport", "reaches", "subjects", "start_styles", "reach_ids", "time_stretch", "plane_offset",
)  # fmt: skip
"""The config fields that choose how the human carries the hand (evaluate and rollout may override them)."""
ENV_FIELDS: tuple[str, ...] = ("obs_set", "action_mode", *TRANSPORT_FIELDS, "randomization")
"""The config fields that choose the environment."""


def env_options(config: dict[str, Any]) -> dict[str, Any]:
    """Environment keyword arguments from a config dict (fields a saved config lacks keep their defaults)."""
    defaults = TrainConfig().as_dict()
    options = {name: config.get(name, defaults[name]) for name in ENV_FIELDS}
    options["reaches"] = options["reaches"] or None
    options["randomization"] = DomainRandomization.parse(options["randomization"] or "")
    return options


PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    # Beyond the paper (ablations in docs/benchmarks.md): twin critics with LayerNorm, a learned temperature,
    # behaviour cloning with a Q-filter, half the episodes started from expert states, tests every 2 epochs.
    "fast": dict(
        twin_q=True,
        learn_alpha=True,
        critic_layer_norm=True,
        bc_weight=1.0,
        expert_starts=0.5,
        episodes=100,
        test_every_epochs=2,
        checkpoint_every_epochs=2,
    ),
}
"""Overrides of the TrainConfig defaults for each named preset."""


@cache
def field_docs() -> dict[str, str]:
    """The one-line docstring under each field of TrainConfig (used for --help)."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(TrainConfig)))
    body = tree.body[0].body
    docs = {}
    for node, nxt in zip(body, body[1:]):
        if isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant):
            docs[node.target.id] = str(nxt.value.value)
    return docs


def field_types() -> dict[str, type]:
    """The scalar type of each field (int, float, bool or str)."""
    out = {}
    for f in fields(TrainConfig):
        t = str(f.type)
        out[f.name] = bool if "bool" in t else int if "int" in t else float if "float" in t else str
    return out


def make_config(preset: str = "paper", **overrides: Any) -> TrainConfig:
    """A validated config: the preset's values, then `overrides` (None values are ignored)."""
    if preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    known = {f.name for f in fields(TrainConfig)}
    values: dict[str, Any] = {"preset": preset, **PRESETS[preset]}
    for key, value in overrides.items():
        if key not in known:
            raise ConfigError(f"unknown config field {key!r}; see 'prosthetic-grasp train --help'")
        if value is not None:
            values[key] = value
    if overrides.get("frames") is not None:
        values["episodes"] = None
    config = TrainConfig(**values)
    validate(config)
    return config


def _check_dataset(c: TrainConfig) -> None:
    """The dataset exists, opens, and matches the run's observation set and action mode."""
    from prosthetic_grasp.env.observations import obs_set_size

    try:
        from prosthetic_grasp.experiments.demos import open_dataset

        dataset = open_dataset(c.expert_dataset)
    except ImportError:
        raise ConfigError("expert_dataset needs minari: pip install 'prosthetic-grasp[demos]'") from None
    except (ValueError, FileNotFoundError) as exc:
        raise ConfigError(f"expert_dataset: {exc}") from None
    n_obs, n_act = dataset.observation_space.shape[0], dataset.action_space.shape[0]
    want_act = 1 if c.action_mode == "synergy" else 5
    if n_obs != obs_set_size(c.obs_set) or n_act != want_act:
        raise ConfigError(
            f"expert_dataset {c.expert_dataset!r} holds {n_obs} observations and {n_act} actions; "
            f"obs_set={c.obs_set} with action_mode={c.action_mode} needs {obs_set_size(c.obs_set)} and {want_act}"
        )


def validate(c: TrainConfig) -> None:
    """Raise ConfigError naming the first field that cannot work."""

    def bad(name: str, allowed: str) -> ConfigError:
        return ConfigError(f"{name}={getattr(c, name)!r} is not allowed: {allowed}")

    if c.preset not in PRESETS:
        raise bad("preset", f"choose one of {', '.join(PRESETS)}")
    if c.obs_set not in OBS_SETS:
        raise bad("obs_set", f"choose one of {', '.join(OBS_SETS)}")
    if c.action_mode not in ACTION_MODES:
        raise bad("action_mode", f"choose one of {', '.join(ACTION_MODES)}")
    if c.transport not in TRANSPORTS:
        raise bad("transport", f"choose one of {', '.join(TRANSPORTS)}")
    if not (isinstance(c.time_stretch, int | float) and math.isfinite(c.time_stretch) and c.time_stretch > 0):
        raise bad("time_stretch", "must be a finite number > 0")
    if not (isinstance(c.plane_offset, int | float) and 0 <= c.plane_offset <= 0.1):
        raise bad("plane_offset", "must be in [0, 0.1] m")
    try:
        DomainRandomization.parse(c.randomization)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if c.transport == "human":
        try:
            select_reaches(load_reaches(c.reaches or None), c.subjects, c.start_styles, c.reach_ids)
        except ReachDataError as exc:
            raise ConfigError(str(exc)) from None
    elif any((c.reaches, c.subjects, c.start_styles, c.reach_ids)):
        raise ConfigError("reaches, subjects, start_styles and reach_ids need transport=human")
    if not (isinstance(c.beta, int | float) and 0.0 <= c.beta <= 1.0):
        raise bad("beta", "must be in [0, 1]")
    if c.frames is None and c.episodes is None:
        raise ConfigError("no budget: set episodes or frames")
    for name in ("episodes", "frames"):
        value = getattr(c, name)
        if value is not None and (not isinstance(value, int) or value <= 0):
            raise bad(name, "the budget must be a whole number > 0")
    for name in ("lr", "reward_scale", "tau"):
        value = getattr(c, name)
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise bad(name, "must be a finite number > 0")
    if c.tau > 1:
        raise bad("tau", "must be in (0, 1]")
    if not 0 <= c.gamma < 1:
        raise bad("gamma", "must be in [0, 1)")
    for name in (
        "buffer_size",
        "batch_size",
        "hidden",
        "layers",
        "policy_steps",
        "epoch_frames",
        "test_every_epochs",
        "checkpoint_every_epochs",
        "keep_checkpoints",
        "torch_threads",
    ):
        value = getattr(c, name)
        if not isinstance(value, int) or value <= 0:
            raise bad(name, "must be a whole number > 0")
    if not isinstance(c.gradient_steps, int) or c.gradient_steps < 1:
        raise bad("gradient_steps", "the update ratio must be a whole number >= 1 (0 would never learn)")
    for name in ("expert_steps", "learning_starts", "test_episodes"):
        value = getattr(c, name)
        if not isinstance(value, int) or value < 0:
            raise bad(name, "must be a whole number >= 0")
    if not (isinstance(c.bc_weight, int | float) and math.isfinite(c.bc_weight) and c.bc_weight >= 0):
        raise bad("bc_weight", "must be a finite number >= 0")
    if not (isinstance(c.expert_starts, int | float) and 0.0 <= c.expert_starts <= 1.0):
        raise bad("expert_starts", "is a probability: must be in [0, 1]")
    if not c.fused_update:
        for name in ("critic_layer_norm", "bc_weight", "bf16"):
            if getattr(c, name):
                raise ConfigError(f"{name} needs fused_update=true (the plain update implements the paper only)")
    if c.bc_weight > 0 and c.beta == 0:
        raise ConfigError(f"bc_weight={c.bc_weight} clones the expert samples of a batch: it needs beta > 0")
    if c.bf16 and not bf16_supported():
        raise ConfigError("bf16 needs a CPU with AVX512-BF16 or AMX; this one has neither: drop --bf16")
    if c.expert_dataset:
        if c.expert_starts > 0:
            raise ConfigError("expert_starts runs the expert live; it cannot be used with expert_dataset")
        _check_dataset(c)
    if c.beta > 0 and c.expert_steps == 0 and not c.expert_dataset:
        raise ConfigError(f"beta={c.beta} needs expert transitions: set expert_steps >= 1 or beta=0")
    if c.beta < 1 and c.policy_steps == 0:
        raise ConfigError("beta < 1 needs agent transitions: policy_steps >= 1")
