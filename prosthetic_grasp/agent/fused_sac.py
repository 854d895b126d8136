"""The same SAC update as `sac.SAC`, with the networks stacked so each layer of all of them is one matmul.

V, the policy, Q (and Q2) and the target V have the same hidden shapes, so their weights live in stacked
tensors (n_nets, in, out) and a forward pass of every network is three batched matmuls instead of fifteen
small ones. Inputs narrower than the widest (s for V and the policy, s + a for Q) are zero-padded, and the
outputs are sliced. The mathematics is that of `SAC.losses` (eqs. 1-4); only floating-point rounding
differs. One fused Adam steps all parameters (element-wise, identical to one Adam per network).
"""

from __future__ import annotations

import copy
import math

import torch
from torch import nn

from prosthetic_grasp.agent.networks import LOG_STD_MAX, LOG_STD_MIN, TanhGaussianPolicy
from prosthetic_grasp.agent.replay_buffer import Batch
from prosthetic_grasp.agent.sac import SAC, ActingAgent, SACSettings, batch_tensors, check_finite


def _pack(modules: list[nn.Sequential], n_in: int, n_out: int) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """Stack the Linear layers of same-shaped MLPs into (n, in, out) weights and (n, 1, out) biases."""
    layers = [[m for m in seq if isinstance(m, nn.Linear)] for seq in modules]
    packed = []
    for depth in range(len(layers[0])):
        lin = [ls[depth] for ls in layers]
        d_in = n_in if depth == 0 else lin[0].in_features
        d_out = n_out if depth == len(layers[0]) - 1 else lin[0].out_features
        w = torch.zeros(len(lin), d_in, d_out)
        b = torch.zeros(len(lin), 1, d_out)
        for i, layer in enumerate(lin):
            w[i, : layer.in_features, : layer.out_features] = layer.weight.detach().T
            b[i, 0, : layer.out_features] = layer.bias.detach()
        packed.append((w, b))
    return packed


def _forward(x: torch.Tensor, layers: list[tuple[torch.Tensor, torch.Tensor]]) -> torch.Tensor:
    """Stacked MLP: x (n, batch, in) -> (n, batch, out)."""
    for i, (w, b) in enumerate(layers):
        x = torch.baddbmm(b, x, w)
        if i < len(layers) - 1:
            x = torch.relu(x)
    return x


class FusedSAC(ActingAgent):
    """Drop-in replacement of `SAC` (same settings, same initial weights for the same seed)."""

    def __init__(self, n_obs: int, n_act: int, settings: SACSettings, seed: int = 0) -> None:
        reference = SAC(n_obs, n_act, settings, seed=seed)  # standard initialization of every network
        self.settings = settings
        self.n_obs, self.n_act = n_obs, n_act
        self.n_q = len(reference.q.critics)
        self.generator = reference.generator
        self.n_in, self.n_out = n_obs + n_act, 2 * n_act
        nets = [reference.value.net, reference.policy.trunk, *reference.q.critics]
        self.params = [nn.Parameter(t) for pair in _pack(nets, self.n_in, self.n_out) for t in pair]
        self.target = [t for pair in _pack([reference.value_target.net], self.n_in, self.n_out) for t in pair]
        self.log_alpha = reference.log_alpha
        self.target_entropy = reference.target_entropy
        self.opt = torch.optim.Adam(self.params, lr=settings.lr, fused=True)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=settings.lr) if settings.learn_alpha else None
        self.policy = TanhGaussianPolicy(n_obs, n_act, settings.hidden, settings.layers)
        self._sync_policy()
        self.updates = 0
        self._pad = torch.zeros(0)

    def _layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        return list(zip(self.params[0::2], self.params[1::2]))

    def _sync_policy(self) -> None:
        """Copy the stacked policy weights into the plain policy network used for acting and export."""
        with torch.no_grad():
            linears = [m for m in self.policy.trunk if isinstance(m, nn.Linear)]
            for depth, (w, b) in enumerate(self._layers()):
                lin = linears[depth]
                lin.weight.copy_(w[1, : lin.in_features, : lin.out_features].T)
                lin.bias.copy_(b[1, 0, : lin.out_features])

    def losses(self, batch: Batch) -> dict[str, torch.Tensor]:
        """The losses of `SAC.losses`, computed with stacked networks."""
        s = self.settings
        obs, action, reward, next_obs, not_done = batch_tensors(batch, s.reward_scale)
        alpha = self.log_alpha.exp().detach()
        n, pad = obs.shape[0], torch.zeros(obs.shape[0], self.n_act)
        s_pad, s2_pad, s_a = torch.cat([obs, pad], 1), torch.cat([next_obs, pad], 1), torch.cat([obs, action], 1)

        # Stage 1: V(s), pi(s), Q_i(s, a) in one stacked pass; the target V(s') apart (no gradient).
        x = torch.stack([s_pad, s_pad] + [s_a] * self.n_q)
        out = _forward(x, self._layers())
        v, pi_out, q_data = out[0, :, 0], out[1], out[2:, :, 0]
        with torch.no_grad():
            v_next = _forward(s2_pad.unsqueeze(0), list(zip(self.target[0::2], self.target[1::2])))[0, :, 0]

        mean, log_std = pi_out.chunk(2, dim=-1)
        log_std = log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)
        noise = torch.randn(mean.shape, generator=self.generator)
        u = mean + log_std.exp() * noise
        new_action = torch.tanh(u)
        log_prob = (-0.5 * noise.pow(2) - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        log_prob = log_prob - (2.0 * (math.log(2.0) - u - nn.functional.softplus(-2.0 * u))).sum(-1)

        # Stage 2: Q_i(s, pi(s)) with Q's weights detached: the policy gradient reaches only the action.
        q_layers = [(w[2:].detach(), b[2:].detach()) for w, b in self._layers()]
        x_new = torch.cat([obs, new_action], 1).unsqueeze(0).expand(self.n_q, n, self.n_in)
        q_new = _forward(x_new, q_layers)[:, :, 0].min(dim=0).values

        loss_v = 0.5 * (v - (q_new - alpha * log_prob).detach()).pow(2).mean()  # eq. (1)
        q_hat = (reward + s.gamma * not_done * v_next).detach()  # eq. (3)
        loss_q = 0.5 * (q_data - q_hat).pow(2).mean(dim=1).sum()  # eq. (2)
        loss_pi = (alpha * log_prob - q_new).mean()  # eq. (4)
        out = {"loss_v": loss_v, "loss_q": loss_q, "loss_pi": loss_pi, "log_prob": log_prob.mean().detach()}
        if s.learn_alpha:
            out["loss_alpha"] = -(self.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
        return out

    def update(self, batch: Batch) -> dict[str, float]:
        """One gradient step on all networks and the Polyak update of the target V (Algorithm 1)."""
        losses = self.losses(batch)
        total = losses["loss_v"] + losses["loss_q"] + losses["loss_pi"]
        check_finite(total, losses, self.updates)
        self.opt.zero_grad(set_to_none=True)
        if self.alpha_opt is not None:
            self.alpha_opt.zero_grad(set_to_none=True)
            total = total + losses["loss_alpha"]
        total.backward()
        self.opt.step()
        if self.alpha_opt is not None:
            self.alpha_opt.step()
        with torch.no_grad():
            tau = self.settings.tau
            for t, p in zip(self.target, self.params):
                t.mul_(1.0 - tau).add_(p[:1], alpha=tau)  # net 0 of the stack is V
        self._sync_policy()
        self.updates += 1
        return {k: float(v.detach()) for k, v in losses.items()}

    def state_dict(self) -> dict:
        return {
            "params": [p.detach().clone() for p in self.params],
            "target": [t.clone() for t in self.target],
            "opt": copy.deepcopy(self.opt.state_dict()),
            "log_alpha": self.log_alpha.detach().clone(),
            "alpha_opt": copy.deepcopy(self.alpha_opt.state_dict()) if self.alpha_opt else None,
            "updates": self.updates,
            "generator": self.generator.get_state(),
            "policy": self.policy.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        with torch.no_grad():
            for p, saved in zip(self.params, state["params"]):
                p.copy_(saved)
            for t, saved in zip(self.target, state["target"]):
                t.copy_(saved)
            self.log_alpha.copy_(state["log_alpha"])
        self.opt.load_state_dict(state["opt"])
        if self.alpha_opt is not None and state["alpha_opt"] is not None:
            self.alpha_opt.load_state_dict(state["alpha_opt"])
        self.updates = int(state["updates"])
        self.generator.set_state(state["generator"])
        self._sync_policy()
