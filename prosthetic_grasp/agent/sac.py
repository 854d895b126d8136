"""Soft Actor-Critic with a state-value network, as in the paper (II-B, eqs. 1-4) and Haarnoja et al. 2018.

The entropy temperature is folded into a reward scale (alpha = 1, rewards multiplied by `reward_scale`).
Options, all off in the paper preset (`SACSettings`): twin Q with clipped double-Q, a learned temperature
with a target entropy, LayerNorm in the hidden layers of V and Q (as in RLPD), bfloat16 products in the
hidden-to-hidden layers, behaviour cloning of a batch's expert samples kept only where Q prefers the
expert's action (the Q-filter of Nair et al. 2018), an ensemble of Q critics (REDQ, Chen et al. 2021) and
CrossQ's batch-renormalized critics without a target network (Bhatt et al. 2024). This is the one definition
of the update; every option is a few lines of `losses`.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from prosthetic_grasp.agent.networks import QNetwork, TanhGaussianPolicy, ValueNetwork, squashed_sample
from prosthetic_grasp.agent.replay_buffer import Batch


class TrainingDivergedError(RuntimeError):
    """A loss became NaN or infinite."""


INITIAL_ALPHA: float = 1.0
"""The entropy temperature at the start: 1, the paper's (Table II folds the temperature into the reward scale)."""


@dataclass(frozen=True, kw_only=True)
class SACSettings:
    """Hyperparameters of the update (paper Table II). No defaults: a run's TrainConfig gives every one
    (`experiments/training/trainer.py: sac_settings`), so a value is written in one place."""

    lr: float
    gamma: float
    tau: float
    reward_scale: float
    hidden: int
    layers: int
    twin_q: bool
    learn_alpha: bool
    target_entropy: float  # of the whole action (the config's per-dimension value times the action's size)
    initial_alpha: float
    critic_layer_norm: bool  # LayerNorm in the hidden layers of V (and its target) and Q
    bf16: bool  # bfloat16 products in the hidden-to-hidden layers of every network
    bc_weight: float  # behaviour cloning with a Q-filter on the expert samples of a batch
    correction_weight: float = 0.0  # a residual's mean correction pulled towards zero, on every sample of a batch
    critic_ensemble: int = 0  # Q critics of an ensemble (REDQ's way; 0: one, or two with twin_q)
    crossq: bool = False  # batch-renormalized V and Q, no target V: V of s and s' in one pass (CrossQ's way)


def batch_tensors(batch: Batch, reward_scale: float) -> tuple[torch.Tensor, ...]:
    """obs, action, scaled reward, next obs and 1 - terminated of a minibatch, as tensors."""
    return (
        torch.as_tensor(batch.obs),
        torch.as_tensor(batch.action),
        torch.as_tensor(batch.reward) * reward_scale,
        torch.as_tensor(batch.next_obs),
        1.0 - torch.as_tensor(batch.terminated),
    )


def q_filter(batch: Batch, q_demo: torch.Tensor, q_policy: torch.Tensor) -> tuple[torch.Tensor, float]:
    """The expert samples of a batch whose action Q values above the policy's, and the expert count (>= 1)."""
    if batch.expert is None:
        expert = torch.zeros(q_policy.shape, dtype=torch.bool)
    else:
        expert = torch.as_tensor(batch.expert, dtype=torch.bool)
    return expert & (q_demo > q_policy), max(float(expert.sum()), 1.0)


def check_finite(total: torch.Tensor, losses: dict[str, torch.Tensor], updates: int) -> None:
    """Raise TrainingDivergedError, naming every loss, when the total is NaN or infinite."""
    if not torch.isfinite(total):
        values = ", ".join(f"{k}={float(v.detach()):.3g}" for k, v in losses.items())
        raise TrainingDivergedError(f"loss became non-finite at update {updates}: {values}")


def policy_action(
    policy: TanhGaussianPolicy, obs: np.ndarray, generator: torch.Generator, deterministic: bool = False
) -> np.ndarray:
    """The policy's action for one normalized observation: a sample (noise from `generator`) or the mean."""
    with torch.no_grad():
        x = torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0)
        a = policy.mean_action(x) if deterministic else policy.sample(x, generator)[0]
    return a.squeeze(0).numpy()


class SAC:
    """Networks, optimizers and the gradient step of Algorithm 1."""

    def __init__(self, n_obs: int, n_act: int, settings: SACSettings, seed: int = 0) -> None:
        self.settings = s = settings
        # The agent's own random stream (action noise), so that runs in one process do not interfere.
        self.generator = torch.Generator().manual_seed(seed)
        self.n_act = n_act
        norm = dict(layer_norm=s.critic_layer_norm, bf16=s.bf16, batch_renorm=s.crossq)
        self.value = ValueNetwork(n_obs, s.hidden, s.layers, **norm)
        self.value_target = ValueNetwork(n_obs, s.hidden, s.layers, **norm)  # (unused with crossq)
        self.value_target.load_state_dict(self.value.state_dict())
        self.value_target.requires_grad_(False)
        self.n_critics = s.critic_ensemble or (2 if s.twin_q else 1)
        self.q = QNetwork(n_obs, n_act, s.hidden, s.layers, n_critics=self.n_critics, **norm)
        self.policy = TanhGaussianPolicy(n_obs, n_act, s.hidden, s.layers, bf16=s.bf16)
        self.v_opt = torch.optim.Adam(self.value.parameters(), lr=s.lr, fused=True)
        self.q_opt = torch.optim.Adam(self.q.parameters(), lr=s.lr, fused=True)
        self.pi_opt = torch.optim.Adam(self.policy.parameters(), lr=s.lr, fused=True)
        self.log_alpha = torch.tensor(float(np.log(s.initial_alpha)), requires_grad=s.learn_alpha)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=s.lr) if s.learn_alpha else None
        self.target_entropy = float(s.target_entropy)
        self.updates = 0

    @property
    def alpha(self) -> float:
        return float(self.log_alpha.detach().exp())

    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """An action for one normalized observation."""
        return policy_action(self.policy, obs, self.generator, deterministic)

    def losses(self, batch: Batch) -> dict[str, torch.Tensor]:
        """J_V (eq. 1), J_Q (eqs. 2-3), J_pi (eq. 4) and, where on, the behaviour-cloning and temperature
        losses, on one batch."""
        s = self.settings
        obs, action, reward, next_obs, not_done = batch_tensors(batch, s.reward_scale)
        alpha = self.log_alpha.exp().detach()

        mean, log_std = self.policy.distribution(obs)
        new_action, log_prob = squashed_sample(mean, log_std, torch.randn(mean.shape, generator=self.generator))
        # Q of the policy's action: gradients flow into the action (for eq. 4) but never into Q's weights.
        self.q.requires_grad_(False)
        q_all = self.q(obs, new_action)
        self.q.requires_grad_(True)
        if s.critic_ensemble:  # REDQ: the value target from the lower of two critics drawn anew, the policy from all
            pair = torch.randperm(self.n_critics, generator=self.generator)[:2]
            q_new, q_pi = q_all[pair].min(dim=0).values, q_all.mean(dim=0)
        else:  # one critic, or clipped double Q
            q_new = q_pi = q_all.min(dim=0).values

        # eq. (1): V towards E_a~pi[Q(s, a) - log pi(a|s)].
        v_target = (q_new - alpha * log_prob).detach()
        if s.crossq:  # V of s and s' in one batch, so both share its normalization; s' bootstraps Q, unfrozen
            v_obs, v_next = self.value(torch.cat([obs, next_obs])).chunk(2)
            v_next = v_next.detach()
        else:
            v_obs = self.value(obs)
            with torch.no_grad():
                v_next = self.value_target(next_obs)
        loss_v = 0.5 * (v_obs - v_target).pow(2).mean()

        # eqs. (2)-(3): Q towards r + gamma V_target(s'); no bootstrap after a termination only.
        q_hat = reward + s.gamma * not_done * v_next
        q_data = self.q(obs, action)
        loss_q = 0.5 * (q_data - q_hat).pow(2).mean(dim=1).sum()

        # eq. (4): KL(pi || exp(Q) / Z) up to a constant, with the reparameterized action.
        loss_pi = (alpha * log_prob - q_pi).mean()

        out = {"loss_v": loss_v, "loss_q": loss_q, "loss_pi": loss_pi, "log_prob": log_prob.mean().detach()}
        if s.bc_weight > 0:  # the mean action towards the expert's, where Q values the expert's action more
            keep, n_expert = q_filter(batch, q_data.detach().min(dim=0).values, q_all.detach().min(dim=0).values)
            out["loss_bc"] = s.bc_weight * ((torch.tanh(mean) - action).pow(2).sum(-1) * keep).sum() / n_expert
        if s.correction_weight > 0:  # a residual's correction towards zero (the expert), where Q is indifferent too
            out["loss_correction"] = s.correction_weight * torch.tanh(mean).pow(2).sum(-1).mean()
        if s.learn_alpha:
            out["loss_alpha"] = -(self.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
        return out

    def update(self, batch: Batch) -> dict[str, float]:
        """One gradient step on psi, theta and phi, then the Polyak update of the target V (Algorithm 1)."""
        losses = self.losses(batch)
        total = losses["loss_v"] + losses["loss_q"] + losses["loss_pi"]
        total = total + losses.get("loss_bc", 0.0) + losses.get("loss_correction", 0.0)  # the policy's optional terms
        check_finite(total, losses, self.updates)
        opts = [self.v_opt, self.q_opt, self.pi_opt] + ([self.alpha_opt] if self.alpha_opt else [])
        for opt in opts:
            opt.zero_grad(set_to_none=True)
        # Each loss reaches only its own network: V's target and Q's target are detached and the policy
        # loss sees Q with frozen weights, so one backward pass gives every gradient of eqs. (1)-(4).
        (total + losses["loss_alpha"] if self.alpha_opt is not None else total).backward()
        for opt in opts:
            opt.step()
        if not self.settings.crossq:  # (CrossQ has no target network)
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
        if "layout" in state:  # written by the stacked update of 0.3.0 (agent/fused_sac.py, since removed)
            state = self._unstack(state)
        for key in ("value", "value_target", "q", "policy", "v_opt", "q_opt", "pi_opt"):
            getattr(self, key).load_state_dict(state[key])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        if self.alpha_opt is not None and state["alpha_opt"] is not None:
            self.alpha_opt.load_state_dict(state["alpha_opt"])
        self.updates = int(state["updates"])
        self.generator.set_state(state["generator"])

    def _unstack(self, state: dict) -> dict:
        """A state of 0.3.0's stacked update as this class's: each network's weights, and their Adam moments,
        sliced out of the stacked (n_nets, in, out) tensors [policy, V, Q1, (Q2)], whose inputs were zero-padded
        to the widest (s + a) and whose outputs to the policy's (2 a)."""
        if state["layout"] != "policy,value,q":
            raise ValueError(f"checkpoint of an unknown stacked layout {state['layout']!r}")
        nets = [self.policy.trunk, self.value.net, *self.q.critics]

        def unstack(stacked: list[torch.Tensor], modules: list[nn.Sequential]) -> list[list[torch.Tensor]]:
            """Per module, its parameters in `parameters()` order (weight, bias of each Linear)."""
            linears = [[m for m in net if isinstance(m, nn.Linear)] for net in modules]
            out: list[list[torch.Tensor]] = [[] for _ in modules]
            for j, t in enumerate(stacked):
                for k, layers in enumerate(linears):
                    lin = layers[j // 2]
                    piece = t[k, : lin.in_features, : lin.out_features].T if j % 2 == 0 else t[k, 0, : lin.out_features]
                    out[k].append(piece.contiguous().clone())
            return out

        weights = unstack(state["params"], nets)
        moments = {name: unstack([state["opt"]["state"][j][name] for j in range(len(state["params"]))], nets)
                   for name in ("exp_avg", "exp_avg_sq")}  # fmt: skip
        step = state["opt"]["state"][0]["step"]

        def module_state(module: nn.Module, tensors: list[torch.Tensor]) -> dict:
            return dict(zip(module.state_dict().keys(), tensors))

        def adam_state(opt: torch.optim.Optimizer, ks: list[int]) -> dict:
            pieces = [(w, a, b) for k in ks for w, a, b in zip(weights[k], moments["exp_avg"][k],
                                                                 moments["exp_avg_sq"][k])]  # fmt: skip
            return {"state": {i: {"step": step.clone(), "exp_avg": a, "exp_avg_sq": b} for i, (_, a, b) in
                              enumerate(pieces)}, "param_groups": opt.state_dict()["param_groups"]}  # fmt: skip

        q_ks = list(range(2, len(nets)))
        return {
            "policy": module_state(self.policy, weights[0]),
            "value": module_state(self.value, weights[1]),
            "value_target": module_state(self.value_target, unstack(state["target"], [self.value_target.net])[0]),
            "q": module_state(self.q, [t for k in q_ks for t in weights[k]]),
            "pi_opt": adam_state(self.pi_opt, [0]),
            "v_opt": adam_state(self.v_opt, [1]),
            "q_opt": adam_state(self.q_opt, q_ks),
            **{key: state[key] for key in ("log_alpha", "alpha_opt", "updates", "generator")},
        }
