"""Soft Actor-Critic with a state-value network, as in the paper (II-B, eqs. 1-4) and Haarnoja et al. 2018.

The entropy temperature is folded into a reward scale (alpha = 1, rewards multiplied by `reward_scale`).
Options, off in the paper preset: twin Q with clipped double-Q, a learned temperature with a target entropy.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch

from prosthetic_grasp.agent.networks import QNetwork, TanhGaussianPolicy, ValueNetwork
from prosthetic_grasp.agent.replay_buffer import Batch


class TrainingDivergedError(RuntimeError):
    """A loss became NaN or infinite."""


@dataclass(frozen=True)
class SACSettings:
    """Hyperparameters of the update (paper Table II)."""

    lr: float = 3e-4
    gamma: float = 0.99
    tau: float = 0.01
    reward_scale: float = 1.0
    hidden: int = 256
    layers: int = 2
    twin_q: bool = False
    learn_alpha: bool = False
    target_entropy: float | None = None  # default -n_act
    initial_alpha: float = 1.0
    critic_layer_norm: bool = False  # FusedSAC only
    bf16: bool = False  # FusedSAC only
    bc_weight: float = 0.0  # FusedSAC only: behaviour cloning with a Q-filter on the expert samples


def batch_tensors(batch: Batch, reward_scale: float) -> tuple[torch.Tensor, ...]:
    """obs, action, scaled reward, next obs and 1 - terminated of a minibatch, as tensors."""
    return (
        torch.as_tensor(batch.obs),
        torch.as_tensor(batch.action),
        torch.as_tensor(batch.reward) * reward_scale,
        torch.as_tensor(batch.next_obs),
        1.0 - torch.as_tensor(batch.terminated),
    )


def check_finite(total: torch.Tensor, losses: dict[str, torch.Tensor], updates: int) -> None:
    """Raise TrainingDivergedError, naming every loss, when the total is NaN or infinite."""
    if not torch.isfinite(total):
        values = ", ".join(f"{k}={float(v.detach()):.3g}" for k, v in losses.items())
        raise TrainingDivergedError(f"loss became non-finite at update {updates}: {values}")


class ActingAgent:
    """What the training loop needs to act: `policy`, `generator` and `log_alpha` set by subclasses."""

    policy: TanhGaussianPolicy
    generator: torch.Generator
    log_alpha: torch.Tensor

    @property
    def alpha(self) -> float:
        return float(self.log_alpha.detach().exp())

    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """An action for one normalized observation."""
        with torch.no_grad():
            x = torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0)
            a = self.policy.mean_action(x) if deterministic else self.policy.sample(x, self.generator)[0]
        return a.squeeze(0).numpy()


class SAC(ActingAgent):
    """Networks, optimizers and the gradient step of Algorithm 1."""

    def __init__(self, n_obs: int, n_act: int, settings: SACSettings, seed: int = 0) -> None:
        self.settings = s = settings
        # The agent's own random stream (action noise), so that runs in one process do not interfere.
        self.generator = torch.Generator().manual_seed(seed)
        self.n_act = n_act
        self.value = ValueNetwork(n_obs, s.hidden, s.layers)
        self.value_target = ValueNetwork(n_obs, s.hidden, s.layers)
        self.value_target.load_state_dict(self.value.state_dict())
        self.value_target.requires_grad_(False)
        self.q = QNetwork(n_obs, n_act, s.hidden, s.layers, n_critics=2 if s.twin_q else 1)
        self.policy = TanhGaussianPolicy(n_obs, n_act, s.hidden, s.layers)
        self.v_opt = torch.optim.Adam(self.value.parameters(), lr=s.lr, fused=True)
        self.q_opt = torch.optim.Adam(self.q.parameters(), lr=s.lr, fused=True)
        self.pi_opt = torch.optim.Adam(self.policy.parameters(), lr=s.lr, fused=True)
        self.log_alpha = torch.tensor(float(np.log(s.initial_alpha)), requires_grad=s.learn_alpha)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=s.lr) if s.learn_alpha else None
        self.target_entropy = float(-n_act if s.target_entropy is None else s.target_entropy)
        self.updates = 0

    def losses(self, batch: Batch) -> dict[str, torch.Tensor]:
        """J_V (eq. 1), J_Q (eqs. 2-3), J_pi (eq. 4) and, if learned, the temperature loss, on one batch."""
        s = self.settings
        obs, action, reward, next_obs, not_done = batch_tensors(batch, s.reward_scale)
        alpha = self.log_alpha.exp().detach()

        new_action, log_prob = self.policy.sample(obs, self.generator)
        # Q of the policy's action: gradients flow into the action (for eq. 4) but never into Q's weights.
        self.q.requires_grad_(False)
        q_new = self.q(obs, new_action).min(dim=0).values  # one critic, or clipped double Q
        self.q.requires_grad_(True)

        # eq. (1): V towards E_a~pi[Q(s, a) - log pi(a|s)].
        v_target = (q_new - alpha * log_prob).detach()
        loss_v = 0.5 * (self.value(obs) - v_target).pow(2).mean()

        # eqs. (2)-(3): Q towards r + gamma V_target(s'); no bootstrap after a termination only.
        with torch.no_grad():
            q_hat = reward + s.gamma * not_done * self.value_target(next_obs)
        loss_q = 0.5 * (self.q(obs, action) - q_hat).pow(2).mean(dim=1).sum()

        # eq. (4): KL(pi || exp(Q) / Z) up to a constant, with the reparameterized action.
        loss_pi = (alpha * log_prob - q_new).mean()

        out = {"loss_v": loss_v, "loss_q": loss_q, "loss_pi": loss_pi, "log_prob": log_prob.mean().detach()}
        if s.learn_alpha:
            out["loss_alpha"] = -(self.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
        return out

    def update(self, batch: Batch) -> dict[str, float]:
        """One gradient step on psi, theta and phi, then the Polyak update of the target V (Algorithm 1)."""
        losses = self.losses(batch)
        total = losses["loss_v"] + losses["loss_q"] + losses["loss_pi"]
        check_finite(total, losses, self.updates)
        opts = [self.v_opt, self.q_opt, self.pi_opt] + ([self.alpha_opt] if self.alpha_opt else [])
        for opt in opts:
            opt.zero_grad(set_to_none=True)
        # Each loss reaches only its own network: V's target and Q's target are detached and the policy
        # loss sees Q with frozen weights, so one backward pass gives every gradient of eqs. (1)-(4).
        (total + losses["loss_alpha"] if self.alpha_opt is not None else total).backward()
        for opt in opts:
            opt.step()
        with torch.no_grad():
            tau = self.settings.tau
            for p, tp in zip(self.value.parameters(), self.value_target.parameters()):
                tp.mul_(1.0 - tau).add_(p, alpha=tau)
        self.updates += 1
        return {k: float(v.detach()) for k, v in losses.items()}

    def state_dict(self) -> dict:
        return {
            "value": self.value.state_dict(),
            "value_target": self.value_target.state_dict(),
            "q": self.q.state_dict(),
            "policy": self.policy.state_dict(),
            "v_opt": copy.deepcopy(self.v_opt.state_dict()),
            "q_opt": copy.deepcopy(self.q_opt.state_dict()),
            "pi_opt": copy.deepcopy(self.pi_opt.state_dict()),
            "log_alpha": self.log_alpha.detach().clone(),
            "alpha_opt": copy.deepcopy(self.alpha_opt.state_dict()) if self.alpha_opt else None,
            "updates": self.updates,
            "generator": self.generator.get_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        for key in ("value", "value_target", "q", "policy", "v_opt", "q_opt", "pi_opt"):
            getattr(self, key).load_state_dict(state[key])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        if self.alpha_opt is not None and state["alpha_opt"] is not None:
            self.alpha_opt.load_state_dict(state["alpha_opt"])
        self.updates = int(state["updates"])
        self.generator.set_state(state["generator"])

