"""Training configuration: one dataclass, named presets, and validation with one-line errors."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

from prosthetic_grasp.env.observations import PIXEL_OBS_SETS
from prosthetic_grasp.env.options import OPTION_NAMES, EnvOptionError, EnvOptions
from prosthetic_grasp.env.settings import SettingError, check_settings, option
from prosthetic_grasp.expert.scripted_expert import EXPERTS
from prosthetic_grasp.system_info import bf16_supported, usable_cores


class ConfigError(ValueError):
    """A configuration mistake, reported in one line naming the field, the value and what is allowed."""


COLLECTORS: tuple[str, ...] = ("inline", "process")
"""Where experience is collected: in the training loop itself, or in a second process (collection.py)."""

FAST_V3: dict[str, Any] = dict(
    twin_q=True,
    learn_alpha=True,
    critic_layer_norm=True,
    bc_weight=1.0,
    expert_starts=0.5,
    hidden=128,
    episodes=100,
    test_every_epochs=2,
    checkpoint_every_epochs=2,
    confirm_episodes=30,
)
"""The fast preset's learner until 2026-12-24 (fast@3): twin critics with LayerNorm, a learned temperature,
behaviour cloning with a Q-filter, half the episodes started from expert states, 2 x 128 units, tests every 2
epochs, its best policy confirmed on 30 more episodes; ablations in docs/benchmarks.md."""

FAST_V4: dict[str, Any] = {**FAST_V3, "residual": True, "lr": 1e-4}
"""fast@4 (2026-12-24): fast@3's learner as a residual on the expert the hand declares, at a third of the learning
rate; its final policy drifted below the expert on 4 of 10 seeds of our hand (docs/benchmarks.md)."""

FAST: dict[str, Any] = {**FAST_V4, "correction_weight": 1.0}
"""The fast preset (fast@5, since 2026-12-24): fast@4 with its correction pulled towards zero (`correction_weight`
1), so the residual stays its expert where Q is indifferent. The policy starts as the expert the hand declares (a
correction of zero), so every hand whose expert grasps gets a policy that grasps from its first test, and keeps it
to the end (docs/benchmarks.md, "The fast preset as a residual"); fast@3 learned the grasp from the
demonstrations in 70-100 episodes on our hand and never on the authors'."""

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "fast": FAST,  # beyond the paper
    # Objects of daily life (docs/results.md, "A generalist"): the fast learner on every YCB item and the paper's
    # cylinder, each reset drawing one, learning a residual on the `reach` expert (since 2026-12-18; before, it
    # imitated the `object` expert, which knows the item: `--set residual=false --set expert=object`), its best
    # checkpoint chosen on the same 40 test episodes at every test (2026-12-18; before: 10 fresh ones, the
    # `objects=ycb` mix). (Trained and measured with 2 x 256 units, the fast preset's size until 2026-12-17.)
    "daily": {**FAST_V3, "hidden": 256, "objects": "ycb,paper_cylinder", "expert": "reach", "residual": True,
              "episodes": 600, "test_episodes": 40, "test_same_episodes": True, "confirm_episodes": 0},
    # Real reaches (docs/differences.md, "The `human` preset"): the recorded reaches of all shipped
    # subjects (narrow them with subjects=...), the expert chosen on recorded reaches, 600 agent episodes.
    "human": dict(transport="human", expert="reach", residual=True, episodes=600),
    # A prosthesis on real reaches (docs/differences.md, "The prosthesis world"): the human preset's learner in
    # the prosthesis world (WORLDS in env/options.py). Its recipe is not settled yet (issue 42).
    "prosthesis": dict(transport="human", expert="reach", residual=True, episodes=600, closing_time=0.8,
                       obs_extra="touch", user="waits", carry="compliant"),
}
"""Overrides of the TrainConfig defaults (and environment options) for each named preset."""


PRESET_VERSIONS: dict[str, int] = {"paper": 1, "fast": 5, "daily": 2, "human": 2, "prosthesis": 1}
"""Each preset's version, recorded in config.json as NAME@VERSION (a config.json with none was written before
versions were recorded, 2026-12-23). A preset whose meaning changes gets the next: fast@2 has 2 x 128 units since
2026-12-17 (fast@1: 2 x 256), fast@3 confirms its best policy on 30 more episodes since 2026-12-24, fast@4 is a
residual at lr 1e-4 and fast@5 adds the correction penalty, both since 2026-12-24; daily@2 and
human@2 learn a residual on the `reach` expert since 2026-12-18 (daily@1 imitated the `object` expert, human@1
the `reach` expert, without a residual)."""

PAST_PRESETS: dict[str, dict[str, Any]] = {
    "fast@1": {**FAST_V3, "hidden": 256, "confirm_episodes": 0},
    "fast@2": {**FAST_V3, "confirm_episodes": 0},
    "fast@3": FAST_V3,
    "fast@4": FAST_V4,
    "human@1": dict(transport="human", expert="reach", episodes=600),
}
"""The values of earlier versions that `--preset NAME@VERSION` rebuilds (the current version is PRESETS)."""


def preset_values(preset: str) -> dict[str, Any]:
    """The overrides of `preset`: NAME for its current version, NAME@VERSION for that version's."""
    name, _, version = preset.partition("@")
    if not version or int(version) == PRESET_VERSIONS[name]:
        return PRESETS[name]
    if preset not in PAST_PRESETS:
        kept = ", ".join(p for p in PAST_PRESETS if p.startswith(f"{name}@")) or "none"
        raise ConfigError(f"preset {preset!r}: this package keeps the values of {name}@{PRESET_VERSIONS[name]} and "
                          f"of earlier versions {kept}; a run of that day has the rest in its config.json")  # fmt: skip
    return PAST_PRESETS[preset]


def preset_name(preset: str) -> str:
    """The preset a config's `preset` names, without its version ("fast@2" -> "fast")."""
    return preset.partition("@")[0]


@dataclass
class TrainConfig:
    """Everything a training run needs; saved as `config.json` in the run directory."""

    preset: str = option(
        "paper",
        "named starting point: paper (Table II, the paper's algorithm), fast (beyond the paper: a residual on the "
        "hand's expert), human (recorded reaches of every shipped subject), daily (every YCB item of --objects ycb) "
        "or prosthesis (the human preset's learner in the prosthesis world); config.json records its version, e.g. "
        "fast@5 (PRESET_VERSIONS), and NAME@VERSION rebuilds an earlier one kept in PAST_PRESETS (fast@3: the fast "
        "preset before the residual)",
    )
    seed: int = option(0, "seed of networks, replay sampling and environments", bounds=(0, math.inf))
    env: EnvOptions = field(default_factory=EnvOptions, metadata={"help": "the environment's options (env/options.py)"})
    beta: float = option(0.3, "demo-use ratio: floor(beta M) of each minibatch comes from the expert buffer",
                         bounds=(0, 1))  # fmt: skip
    expert: str = option(
        "paper",
        "the scripted expert that fills D': paper (eq. 5 as published), reach (chosen on recorded reaches), open "
        "(fully open while approaching), object (the member of the expert family best on each item of --objects) or "
        "oracle (a member that grasped each shipped recording) or member:N (member N of the 48 of `solvable`'s "
        "expert family, e.g. the best fixed rule of a human-loso table)", choices=EXPERTS,
    )
    expert_dataset: str = option(
        "", "fill the expert buffer from this Minari dataset ('prosthetic-grasp demos') instead of live expert steps"
    )
    episodes: int | None = option(500, "budget in agent episodes (used unless frames is set)", positive=True)
    frames: int | None = option(
        None, "budget in agent frames (environment steps of the policy); overrides episodes", positive=True
    )
    lr: float = option(3e-4, "learning rate of V, Q and the policy (Adam)", positive=True)
    buffer_size: int = option(1_000_000, "capacity of each replay buffer, D and D'", positive=True)
    batch_size: int = option(128, "minibatch size M", positive=True)
    tau: float = option(0.01, "Polyak coefficient of the target value network", positive=True, bounds=(0, 1))
    gamma: float = option(0.99, "discount factor", bounds=(0, 1), below_high=True)
    reward_scale: float = option(
        5.0, "rewards are multiplied by this (the entropy temperature folded into the reward, alpha = 1/scale)",
        positive=True,
    )
    normalize_obs: bool = option(
        True, "normalize observations by running mean and std, clipped at 5 (the authors' implementation)"
    )
    twin_q: bool = option(False, "two Q networks with clipped double-Q (modern SAC; off in the paper)")
    learn_alpha: bool = option(
        False, "learn the entropy temperature towards target_entropy (modern SAC; off in the paper)"
    )
    target_entropy: float = option(-1.0, "target entropy per action dimension, when learn_alpha is on")
    critic_layer_norm: bool = option(False, "LayerNorm in the hidden layers of V and Q (as in RLPD; off in the paper)")
    critic_ensemble: int = option(
        0, "an ensemble of this many Q critics (REDQ: V's target from the lower of two drawn at each update, the "
        "policy from their mean); 0: off (one critic, or two with twin_q)", bounds=(0, math.inf),
    )  # fmt: skip
    crossq: bool = option(
        False, "CrossQ's critics: batch renormalization in V and Q and no target V (V of s and s' in one pass); "
        "replaces LayerNorm where both are on",
    )  # fmt: skip
    bc_weight: float = option(
        0.0, "behaviour cloning of the batch's expert samples where Q prefers the expert (Q-filter); 0 = off",
        bounds=(0, math.inf),
    )
    correction_weight: float = option(
        0.0, "with residual: adds W x the mean squared correction (tanh of the policy's mean) over every sample of "
        "a batch, so where Q is indifferent the policy stays the expert; 0 = off", bounds=(0, math.inf),
    )
    expert_starts: float = option(
        0.0, "probability that the expert leads an agent episode's approach (into D') before the agent takes over",
        bounds=(0, 1),
    )
    residual: bool = option(
        False, "the policy learns a correction added to the expert's command (residual learning on the scripted "
        "expert, clipped to [-1, 1]); D' holds corrections of zero; a zero policy is the expert itself",
    )
    demonstrator: str = option(
        "", "with residual: the scripted expert that acts in D' and leads expert-state starts, its steps stored as "
        "the corrections that turn the expert's command into its own (e.g. object or oracle, which know the item "
        "or the recording, for a policy that acts without knowing them); empty: the expert itself",
        choices=("", *EXPERTS),
    )
    bf16: bool = option(False, "bfloat16 matrix products in the hidden layers (needs a CPU with AVX512-BF16 or AMX)")
    hidden: int = option(256, "units per hidden layer", positive=True)
    layers: int = option(2, "hidden layers per network", positive=True)
    policy_steps: int = option(1, "environment steps with the policy into D per iteration", positive=True)
    expert_steps: int = option(
        1, "environment steps with the expert into D' per iteration", bounds=(0, math.inf)
    )
    gradient_steps: int = option(1, "gradient steps per iteration (0 would never learn)", positive=True)
    learning_starts: int = option(
        1000, "agent frames collected before the first gradient step", bounds=(0, math.inf)
    )
    epoch_frames: int = option(1000, "frames per epoch (paper: 1000)", positive=True)
    test_every_epochs: int = option(10, "test the policy every this many epochs (paper: 10)", positive=True)
    test_episodes: int = option(
        10, "episodes per test, with the policy's mean action (paper: 10)", bounds=(0, math.inf)
    )
    test_same_episodes: bool = option(
        False, "every test runs the same episodes (the first test's), so the best checkpoint is chosen on one set; "
        "off: fresh episodes at each test",
    )
    confirm_episodes: int = option(
        0, "best_policy.pt: a test that beats the best so far is confirmed on this many more episodes (the same "
        "ones at every confirmation) before its policy replaces the kept one, and at the end the final policy is "
        "kept instead where it confirms at least as well; 0: the test alone chooses (the paper's way)",
        bounds=(0, math.inf),
    )
    checkpoint_every_epochs: int = option(10, "write a checkpoint every this many epochs", positive=True)
    keep_checkpoints: int = option(3, "how many of the newest checkpoints to keep", positive=True)
    torch_threads: int = option(
        1, "PyTorch CPU threads (1 is fastest for these small networks on 2 cores)", positive=True
    )
    collector: str = option(
        "inline",
        "where experience is collected: inline (the paper's sequential loop) or process (a second process on a "
        "second core, acting with the policy of one iteration's gradient steps before, while this one updates)",
        choices=COLLECTORS,
    )

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (config.json): the learning settings, and the environment's under "env"."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["env"] = self.env.as_dict()
        return out

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> TrainConfig:
        """From a saved config.json, validated: fields added since it was written take the value they had then
        (`ADDED_FIELDS`), other fields it lacks the preset's, retired ones are dropped. Its preset keeps the label
        it was saved with: a version, or none (saved before versions were recorded)."""
        added = {k: v for k, v in ADDED_FIELDS.items() if k not in values}
        config = make_config(**added, **{k: v for k, v in values.items() if k not in RETIRED_FIELDS})
        config.preset = values.get("preset", config.preset)
        return config


RETIRED_FIELDS: tuple[str, ...] = ("fused_update",)
"""Fields of older config.json files that no longer exist (0.3: the stacked update, now the one SAC)."""


ADDED_FIELDS: dict[str, Any] = {"residual": False, "test_same_episodes": False, "demonstrator": "",
                                "confirm_episodes": 0, "critic_ensemble": 0, "crossq": False,
                                "correction_weight": 0.0}  # fmt: skip
"""Fields added after configs were first saved, with the behaviour of the versions before them: a config.json
without the field gets this value, not the preset's (a preset may have taken the field up since)."""

LEARNING_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(TrainConfig) if f.name != "env")


def env_of(config: dict[str, Any]) -> EnvOptions:
    """The environment options of a saved config (config.json, or a policy file's config)."""
    return EnvOptions.from_dict(split_settings(config)[1])


def split_settings(values: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(learning settings, environment options) of a flat mapping that may also hold a nested "env"."""
    values = dict(values)
    env = dict(values.pop("env", None) or {})
    env.update({k: values.pop(k) for k in list(values) if k in OPTION_NAMES})
    return values, env


def make_config(preset: str = "paper", **overrides: Any) -> TrainConfig:
    """A validated config: the preset's values, then `overrides` (None values are ignored).

    `overrides` may name environment options directly (obs_set="O3") or nest them (env={"obs_set": "O3"}).
    """
    _check_preset(preset)
    name = preset_name(preset)
    learning, env = split_settings(overrides)
    preset_learning, preset_env = split_settings(preset_values(preset))
    env = {**preset_env, **{k: v for k, v in env.items() if v is not None}}
    label = preset if "@" in preset else f"{name}@{PRESET_VERSIONS[name]}"  # (a saved config keeps its version)
    values: dict[str, Any] = {"preset": label, **preset_learning}
    for key, value in learning.items():
        if key not in LEARNING_FIELDS:
            raise ConfigError(f"unknown config field {key!r}; see 'prosthetic-grasp train --help'")
        if value is not None:
            values[key] = value
    if learning.get("frames") is not None:
        values["episodes"] = None
    try:
        values["env"] = EnvOptions.from_dict(env)
    except EnvOptionError as exc:
        raise ConfigError(str(exc)) from None
    config = TrainConfig(**values)
    validate(config)
    return config


def _check_dataset(c: TrainConfig) -> None:
    """The dataset exists, opens, and matches the run's observation set and action mode."""
    from prosthetic_grasp.env.hands import load_hand
    from prosthetic_grasp.env.observations import obs_set_size

    try:
        from prosthetic_grasp.experiments.datasets.demos import open_dataset

        dataset = open_dataset(c.expert_dataset)
    except ImportError:
        raise ConfigError("expert_dataset needs minari: pip install 'prosthetic-grasp[demos]'") from None
    except (ValueError, FileNotFoundError) as exc:
        raise ConfigError(f"expert_dataset: {exc}") from None
    n_obs, n_act = dataset.observation_space.shape[0], dataset.action_space.shape[0]
    e = c.env
    hand = load_hand(e.hand)
    want_act = e.n_actions()
    want_obs = obs_set_size(e.obs_set, hand.n_joints, e.extra_elements(), len(hand.touch_sites)) * e.obs_history
    if n_obs != want_obs or n_act != want_act:
        raise ConfigError(
            f"expert_dataset {c.expert_dataset!r} holds {n_obs} observations and {n_act} actions; "
            f"obs_set={e.obs_set} (obs_history={e.obs_history}) with action_mode={e.action_mode} on hand "
            f"{e.hand!r} needs {want_obs} and {want_act}"
        )


def _check_preset(preset: str) -> None:
    """ConfigError unless `preset` is a preset's name, or NAME@VERSION of one of its versions so far."""
    name, at, version = preset.partition("@") if isinstance(preset, str) else ("", "", "")
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    if at and not (version.isdigit() and 1 <= int(version) <= PRESET_VERSIONS[name]):
        raise ConfigError(f"preset {preset!r}: {name} has versions 1 to {PRESET_VERSIONS[name]} (PRESET_VERSIONS)")


def validate(c: TrainConfig) -> None:
    """Raise ConfigError naming the first field that cannot work: each field as its declaration allows
    (settings.check_settings, which also gives each its canonical form), then the rules between fields."""
    try:
        check_settings(c)
    except SettingError as exc:
        raise ConfigError(str(exc)) from None
    _check_preset(c.preset)
    if c.demonstrator and not c.residual:
        raise ConfigError(f"demonstrator={c.demonstrator!r} acts beside the expert a residual policy corrects: set "
                          f"residual=true, or expert={c.demonstrator!r} without it")  # fmt: skip
    if c.env.obs_set in PIXEL_OBS_SETS:
        raise ConfigError(f"obs_set={c.env.obs_set} (the palm camera) is learned by distillation: train a state "
                          "policy (O0-O5), then 'prosthetic-grasp distill RUN_DIR --out DIR'")  # fmt: skip
    try:
        c.env.human_reaches()  # the recordings load and the selection is not empty
    except EnvOptionError as exc:
        raise ConfigError(str(exc)) from None
    if c.frames is None and c.episodes is None:
        raise ConfigError("no budget: set episodes or frames")
    if c.critic_ensemble == 1:
        raise ConfigError("critic_ensemble=1 is not an ensemble: give 0 (off: one critic, or two with twin_q) or a "
                          "size of at least 2, e.g. 5")  # fmt: skip
    if c.correction_weight > 0 and not c.residual:
        raise ConfigError(f"correction_weight={c.correction_weight} pulls a residual's correction towards zero: set "
                          "residual=true, or correction_weight=0")  # fmt: skip
    if c.bc_weight > 0 and c.beta == 0:
        raise ConfigError(f"bc_weight={c.bc_weight} clones the expert samples of a batch: it needs beta > 0")
    cores = usable_cores()
    if c.collector == "process" and c.torch_threads + 1 > cores:
        fix = f"use torch_threads={cores - 1} or collector=inline" if cores > 1 else "use collector=inline"
        raise ConfigError(f"collector=process needs a core of its own beside torch_threads={c.torch_threads}, and "
                          f"this machine has {cores} core(s): {fix}")  # fmt: skip
    if c.bf16 and not bf16_supported():
        raise ConfigError("bf16 needs a CPU with AVX512-BF16 or AMX; this one has neither: drop --bf16")
    if c.expert_dataset:
        if c.residual:
            raise ConfigError("residual learns a correction to the live expert; it cannot be used with expert_dataset")
        if c.expert_starts > 0:
            raise ConfigError("expert_starts runs the expert live; it cannot be used with expert_dataset")
        _check_dataset(c)
    if c.beta > 0 and c.expert_steps == 0 and not c.expert_dataset:
        raise ConfigError(f"beta={c.beta} needs expert transitions: set expert_steps >= 1 or beta=0")
