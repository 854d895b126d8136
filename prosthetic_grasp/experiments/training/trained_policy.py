"""A trained policy loaded from a run directory, acting from raw observations."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from prosthetic_grasp.agent.networks import TanhGaussianPolicy
from prosthetic_grasp.agent.normalization import ObservationNormalizer, normalize
from prosthetic_grasp.env.hands import load_hand
from prosthetic_grasp.env.observations import obs_set_layout
from prosthetic_grasp.experiments.training.checkpoint import CorruptCheckpointError, load_checkpoint
from prosthetic_grasp.experiments.training.config import env_of
from prosthetic_grasp.experiments.training.run_dir import run_policy_file
from prosthetic_grasp.expert.scripted_expert import ScriptedExpert, make_expert, with_correction


def policy_payload(policy_state: dict, normalizer: ObservationNormalizer, config: dict, **extra: Any) -> dict:
    """What a policy file holds: the policy's weights, its observation normalization and the run config."""
    mean, inv_std = normalizer.scale()
    return {
        "policy": policy_state,
        "obs_mean": mean,
        "obs_inv_std": inv_std,
        "obs_clip": normalizer.clip if normalizer.enabled else float("inf"),
        "config": config,
        **extra,
    }



def policy_network(config: Mapping[str, Any], n_obs: int, n_act: int, bf16: bool = False) -> TanhGaussianPolicy:
    """The policy network a run's config (TrainConfig.as_dict(), or a policy file's) describes, its weights still
    to load: the shape SAC trains (`sac_settings`), for acting outside the learner."""
    return TanhGaussianPolicy(n_obs, n_act, int(config["hidden"]), int(config["layers"]), bf16=bf16)

class TrainedPolicy:
    """Normalizes the observation, then takes the tanh of the Gaussian's mean (the test-time action); a policy
    trained with `residual` adds it to its scripted expert's command, which reads the step's `info`."""

    def __init__(self, payload: dict[str, Any]) -> None:
        cfg = payload["config"]
        self.config = cfg
        self.env_options = env_of(cfg)
        state = payload["policy"]
        n_obs = state["trunk.0.weight"].shape[1]
        n_act = state[f"trunk.{2 * cfg['layers']}.weight"].shape[0] // 2
        self.policy = policy_network(cfg, n_obs, n_act)
        self.policy.load_state_dict(state)
        self.policy.eval()
        self.obs_mean = np.asarray(payload["obs_mean"], dtype=np.float32)
        self.obs_inv_std = np.asarray(payload["obs_inv_std"], dtype=np.float32)
        self.obs_clip = float(payload["obs_clip"])
        self.n_obs, self.n_act = n_obs, n_act
        # A residual policy's expert, whose command it corrects (None: the policy's action is the command).
        self.expert = (make_expert(cfg.get("expert", "paper"), n_act, load_hand(self.env_options.hand))
                       if cfg.get("residual") else None)  # fmt: skip

    @property
    def residual(self) -> bool:
        """Trained with `residual`: it acts by correcting its scripted expert."""
        return self.expert is not None

    @classmethod
    def from_file(cls, path: str | Path) -> TrainedPolicy:
        """From a policy.pt written by training, or from a checkpoint."""
        path = Path(path)
        if path.parent.name == "checkpoints":
            state = load_checkpoint(path, segments=False)
            norm = ObservationNormalizer(1)
            norm.load_state_dict(state["normalizer"])
            return cls(policy_payload(state["agent"]["policy"], norm, state["config"]))
        return cls(_read_payload(path))

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        return normalize(obs, self.obs_mean, self.obs_inv_std, self.obs_clip)

    def __call__(self, obs: np.ndarray, info: Mapping[str, Any] | None = None) -> np.ndarray:
        with torch.no_grad():
            x = torch.as_tensor(self.normalize(np.asarray(obs))).unsqueeze(0)
            action = self.policy.mean_action(x).squeeze(0).numpy()
        if self.expert is None:
            return action
        if info is None:
            raise ValueError("a residual policy corrects its expert, which needs the step's info (closure, distances)")
        return with_correction(self.expert.act(info), action)


def residual_metadata(policy: TrainedPolicy) -> dict[str, Any]:
    """What a controller needs to compose a residual policy's command from the measurement alone: its expert's
    parameters (eq. 5), and where the expert's inputs lie in the measurement vector: the table-plane distance
    to the object axis (`r_rel`'s first two entries, or `abs_r_rel_xy`) and the closure h (its element, or the
    proximal joints' angles with their open and closed angles). ValueError when the policy cannot have them."""
    expert = policy.expert
    if not isinstance(expert, ScriptedExpert):
        raise ValueError(f"this policy corrects the expert {policy.config.get('expert')!r}, which reads which item "
                         "or recording it carries (a controller cannot): a deployable residual policy trains with "
                         "--expert paper, reach or open")  # fmt: skip
    env = policy.env_options
    hand = load_hand(env.hand)
    starts = {element: start for element, start, _ in obs_set_layout(env.obs_set, hand.n_joints)}
    need = "its expert reads the distance to the object and the closure: export needs O0, O1, O3 or O4"
    if "r_rel" in starts:
        distance = {"r_rel": starts["r_rel"]}
    elif "abs_r_rel_xy" in starts:
        distance = {"abs_r_rel_xy": starts["abs_r_rel_xy"]}
    else:
        raise ValueError(f"a residual policy on obs_set={env.obs_set}: {need}")
    if "closure" in starts:
        closure: dict[str, Any] = {"element": starts["closure"]}
    elif "position" in starts:  # h from the proximal joints' angles, as the environment reads it
        joints = [starts["position"] + hand.joints.index(name) for name in hand.proximal_joints]
        closure = {"joints": joints, "open": list(hand.open), "closed": list(hand.closed)}
    else:
        raise ValueError(f"a residual policy on obs_set={env.obs_set}: {need}")
    rule = {k: getattr(expert, k) for k in ("gain", "h_open", "h_closed", "critical_distance", "close_distance")}
    return {"expert": rule, "distance": distance, "closure": closure}


def _read_payload(path: Path) -> dict[str, Any]:
    """What a policy file holds; CorruptCheckpointError when it cannot be read."""
    try:
        return torch.load(path, weights_only=False)
    except Exception as exc:  # noqa: BLE001
        raise CorruptCheckpointError(f"{path}: cannot be loaded ({type(exc).__name__})") from None


class OutdatedPolicyError(ValueError):
    """A policy file whose observations this version's environment no longer gives, in one line."""


class DistilledPolicy:
    """A palm-camera student written by `prosthetic-grasp distill`: O6 observation in, command out."""

    def __init__(self, payload: dict[str, Any]) -> None:
        from prosthetic_grasp.agent.student import StudentPolicy
        from prosthetic_grasp.env.hands import load_hand
        from prosthetic_grasp.env.observations import sensed_size

        self.config = payload["config"]
        self.env_options = env_of(self.config)
        arch = payload["arch"]
        hand = load_hand(self.env_options.hand)
        want = sensed_size(hand.n_joints, len(hand.touch_sites))
        if arch["n_sensed"] != want:
            why = (f"touch sensing added {len(hand.touch_sites)} (docs/differences.md)"
                   if arch["n_sensed"] == sensed_size(hand.n_joints) else "its hand's model has changed")  # fmt: skip
            raise OutdatedPolicyError(f"this student reads {arch['n_sensed']} sensed values; O6 on hand "
                                      f"{self.env_options.hand!r} now gives {want} ({why}): distill it again")
        self.student = StudentPolicy(tuple(arch["image_shape"]), arch["n_sensed"], arch["n_act"])
        self.student.load_state_dict(payload["student"])
        self.student.eval()
        self.n_act = int(arch["n_act"])
        self.image_shape = self.student.image_shape

    def __call__(self, obs: Mapping[str, np.ndarray], info: Mapping[str, Any] | None = None) -> np.ndarray:
        return self.student.act(obs)


RunPolicy = TrainedPolicy | DistilledPolicy
"""What a run directory's policy file holds: a state policy (train) or a camera student (distill)."""


def load_policy_file(path: str | Path) -> RunPolicy:
    """The policy in a policy file or checkpoint of `train`, or in a policy file of `distill`."""
    path = Path(path)
    if path.parent.name == "checkpoints":
        return TrainedPolicy.from_file(path)
    payload = _read_payload(path)
    if isinstance(payload, dict) and payload.get("kind") == "student":
        return DistilledPolicy(payload)
    return TrainedPolicy(payload)


def load_run_policy(run_dir: str | Path, checkpoint: str = "final") -> RunPolicy:
    """The trained or distilled policy of a run; FileNotFoundError or CorruptCheckpointError in one line."""
    path = run_policy_file(run_dir, checkpoint)
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist; train first, or pass --checkpoint final|best|FILE")
    return load_policy_file(path)
