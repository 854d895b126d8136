"""The SAC update of `sac.SAC` on stacked networks with hand-derived gradients: the fast implementation.

The policy, V and Q (Q2) have the same hidden shapes, so their weights live in stacked tensors
(n_nets, in, out) and a forward pass of all of them is one batched matmul per layer (`stacked_mlp`).
Inputs narrower than the widest (s for V and the policy, s + a for Q) are zero-padded and the outputs
sliced. The gradients of eqs. (1)-(4) are written out (`_gradients`) instead of recorded by autograd;
`losses` computes the same losses with autograd and is what the tests check the gradients against.
Only floating-point rounding differs from `SAC`. One fused Adam steps all parameters (element-wise, the
same as one Adam per network).

Options beyond the paper, all off by default (`SACSettings`): LayerNorm in the critics' hidden layers
(as in RLPD), bfloat16 matrix products in the hidden-to-hidden layers, and a behaviour-cloning term on
the expert samples of a batch kept only where Q prefers the expert's action (the Q-filter of Nair et
al. 2018).
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch import nn

from prosthetic_grasp.agent import stacked_mlp
from prosthetic_grasp.agent.networks import LOG_STD_MAX, LOG_STD_MIN, TanhGaussianPolicy, squashed_sample
from prosthetic_grasp.agent.replay_buffer import Batch
from prosthetic_grasp.agent.sac import SAC, ActingAgent, SACSettings, batch_tensors, check_finite

POLICY, VALUE, FIRST_Q = 0, 1, 2  # positions in the stack
LAYOUT = "policy,value,q"  # saved with the state, so a checkpoint of another order is refused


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


class FusedSAC(ActingAgent):
    """Drop-in replacement of `SAC` (same settings, same initial weights for the same seed)."""

    def __init__(self, n_obs: int, n_act: int, settings: SACSettings, seed: int = 0) -> None:
        reference = SAC(n_obs, n_act, settings, seed=seed)  # standard initialization of every network
        self.settings = s = settings
        self.n_obs, self.n_act = n_obs, n_act
        self.n_q = len(reference.q.critics)
        self.generator = reference.generator
        self.n_in, self.n_out = n_obs + n_act, 2 * n_act
        nets = [reference.policy.trunk, reference.value.net, *reference.q.critics]
        self.params = [nn.Parameter(t) for pair in _pack(nets, self.n_in, self.n_out) for t in pair]
        self.target = [t for pair in _pack([reference.value_target.net], self.n_in, self.n_out) for t in pair]
        self.log_alpha = reference.log_alpha
        self.target_entropy = reference.target_entropy
        self.opt = torch.optim.Adam(self.params, lr=s.lr, fused=True)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=s.lr) if s.learn_alpha else None
        self._policy = TanhGaussianPolicy(n_obs, n_act, s.hidden, s.layers)
        self._policy_stale = True
        # Stack positions from which hidden layers are normalized: the critics (V, Q), not the policy.
        self.norm_main: int | None = VALUE if s.critic_layer_norm else None
        self.norm_critic: int | None = 0 if s.critic_layer_norm else None
        self.low = frozenset(range(1, s.layers)) if s.bf16 else frozenset()  # hidden-to-hidden products
        self.updates = 0

    @property
    def policy(self) -> TanhGaussianPolicy:  # type: ignore[override]
        """The policy as a plain network (for saving and export), copied from the stack when it changed."""
        if self._policy_stale:
            self._sync_policy()
        return self._policy

    def _layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        return list(zip(self.params[0::2], self.params[1::2]))

    def _target_layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        return list(zip(self.target[0::2], self.target[1::2]))

    def _sync_policy(self) -> None:
        """Copy the stacked policy weights into the plain policy network."""
        with torch.no_grad():
            linears = [m for m in self._policy.trunk if isinstance(m, nn.Linear)]
            for lin, (w, b) in zip(linears, self._layers()):
                lin.weight.copy_(w[POLICY, : lin.in_features, : lin.out_features].T)
                lin.bias.copy_(b[POLICY, 0, : lin.out_features])
        self._policy_stale = False

    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """An action for one normalized observation, from the stacked weights (as `ActingAgent.act`)."""
        with torch.no_grad():
            x = torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0)
            layers = self._layers()
            for i, (w, b) in enumerate(layers):
                x = torch.addmm(b[POLICY], x, w[POLICY, : x.shape[1]])
                if i < len(layers) - 1:
                    x = torch.relu(x)
            mean, log_std = x[:, : self.n_act], x[:, self.n_act :].clamp(LOG_STD_MIN, LOG_STD_MAX)
            if deterministic:
                return torch.tanh(mean).squeeze(0).numpy()
            noise = torch.randn(mean.shape, generator=self.generator)
            return squashed_sample(mean, log_std, noise)[0].squeeze(0).numpy()

    def _inputs(self, obs: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Stacked inputs of the policy, V and each Q, and the zero padding of a state to the widest input."""
        pad = torch.zeros(obs.shape[0], self.n_act)
        s_pad = torch.cat([obs, pad], 1)
        return torch.stack([s_pad, s_pad] + [torch.cat([obs, action], 1)] * self.n_q), pad

    def _bc_mask(self, batch: Batch, q_demo: torch.Tensor, q_new: torch.Tensor) -> tuple[torch.Tensor, float]:
        """Expert samples whose action Q values above the policy's (the Q-filter), and the expert count."""
        if batch.expert is None:
            expert = torch.zeros(q_new.shape, dtype=torch.bool)
        else:
            expert = torch.as_tensor(batch.expert, dtype=torch.bool)
        return expert & (q_demo > q_new), max(float(expert.sum()), 1.0)

    # ------------------------------------------------------------------------------------------
    def losses(self, batch: Batch) -> dict[str, torch.Tensor]:
        """The losses of `SAC.losses` (and the options) with autograd: the reference for `_gradients`."""
        s = self.settings
        obs, action, reward, next_obs, not_done = batch_tensors(batch, s.reward_scale)
        alpha = self.log_alpha.exp().detach()
        x, pad = self._inputs(obs, action)
        out = stacked_mlp.reference_forward(x, self._layers(), self.norm_main)
        with torch.no_grad():
            target_in = torch.cat([next_obs, pad], 1).unsqueeze(0)
            v_next = stacked_mlp.reference_forward(target_in, self._target_layers(), self.norm_critic)[0, :, 0]
        mean, log_std = out[POLICY].chunk(2, dim=-1)
        noise = torch.randn(mean.shape, generator=self.generator)
        new_action, log_prob = squashed_sample(mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX), noise)
        q_layers = [(w[FIRST_Q:].detach(), b[FIRST_Q:].detach()) for w, b in self._layers()]
        x_new = torch.cat([obs, new_action], 1).unsqueeze(0).expand(self.n_q, -1, -1)
        q_new = stacked_mlp.reference_forward(x_new, q_layers, self.norm_critic)[:, :, 0].min(dim=0).values
        v, q_data = out[VALUE, :, 0], out[FIRST_Q:, :, 0]
        out_losses = {
            "loss_v": 0.5 * (v - (q_new - alpha * log_prob).detach()).pow(2).mean(),  # eq. (1)
            "loss_q": 0.5 * (q_data - (reward + s.gamma * not_done * v_next)).pow(2).mean(dim=1).sum(),  # eqs. (2-3)
            "loss_pi": (alpha * log_prob - q_new).mean(),  # eq. (4)
            "log_prob": log_prob.mean().detach(),
        }
        if s.bc_weight > 0:
            keep, n_expert = self._bc_mask(batch, q_data.min(dim=0).values.detach(), q_new.detach())
            sq = (torch.tanh(mean) - action).pow(2).sum(-1)
            out_losses["loss_bc"] = s.bc_weight * (sq * keep).sum() / n_expert
        if s.learn_alpha:
            out_losses["loss_alpha"] = -(self.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
        return out_losses

    def _gradients(self, batch: Batch) -> tuple[list[torch.Tensor], dict[str, torch.Tensor], torch.Tensor | None]:
        """Gradients of every stacked parameter, the losses, and the temperature's gradient (if learned)."""
        s = self.settings
        obs, action, reward, next_obs, not_done = batch_tensors(batch, s.reward_scale)
        n, n_act = obs.shape[0], self.n_act
        alpha = self.log_alpha.detach().exp()
        layers, tlayers = self._layers(), self._target_layers()
        weights = stacked_mlp.cast_weights(layers, self.low)
        with torch.no_grad():
            # Forward: the policy, V(s) and Q_i(s, a) together; the target V(s') apart.
            x, pad = self._inputs(obs, action)
            out, cache = stacked_mlp.forward(x, layers, weights, self.norm_main)
            target_in = torch.cat([next_obs, pad], 1).unsqueeze(0)
            tweights = stacked_mlp.cast_weights(tlayers, self.low)
            v_next = stacked_mlp.forward(target_in, tlayers, tweights, self.norm_critic)[0][0, :, 0]
            mean, log_std_raw = out[POLICY, :, :n_act], out[POLICY, :, n_act:]
            log_std = log_std_raw.clamp(LOG_STD_MIN, LOG_STD_MAX)
            noise = torch.randn(mean.shape, generator=self.generator)
            new_action, log_prob = squashed_sample(mean, log_std, noise)
            # Q_i(s, pi(s)) with Q's weights: the policy's gradient reaches only the action.
            q_layers = [(w[FIRST_Q:], b[FIRST_Q:]) for w, b in layers]
            x_new = torch.cat([obs, new_action], 1).unsqueeze(0).expand(self.n_q, -1, -1)
            q_new_all, q_cache = stacked_mlp.forward(x_new, q_layers, [w[FIRST_Q:] for w in weights], self.norm_critic)
            q_new, pick = q_new_all[:, :, 0].min(dim=0)
            v, q_data = out[VALUE, :, 0], out[FIRST_Q:, :, 0]
            v_err = v - (q_new - alpha * log_prob)  # eq. (1)
            q_err = q_data - (reward + s.gamma * not_done * v_next)  # eqs. (2)-(3)
            losses = {
                "loss_v": 0.5 * v_err.pow(2).mean(),
                "loss_q": 0.5 * q_err.pow(2).mean(dim=1).sum(),
                "loss_pi": (alpha * log_prob - q_new).mean(),  # eq. (4)
                "log_prob": log_prob.mean(),
            }

            # d loss_pi / d action through the chosen critic, then through tanh and the reparameterization.
            g_q = torch.zeros_like(q_new_all)
            g_q[:, :, 0] = nn.functional.one_hot(pick, self.n_q).T.to(g_q.dtype) * (-1.0 / n)
            _, g_in = stacked_mlp.backward(g_q, q_cache, self.norm_critic, weight_grads=False, input_grad=True)
            assert g_in is not None  # input_grad=True
            dq_da = g_in[:, :, self.n_obs :].sum(0)
            d_u = (2.0 / n) * alpha * new_action + dq_da * (1.0 - new_action.pow(2))  # d log pi / du = 2 tanh(u)
            d_mean = d_u
            in_range = (log_std_raw >= LOG_STD_MIN) & (log_std_raw <= LOG_STD_MAX)
            d_log_std = (d_u * log_std.exp() * noise - alpha / n) * in_range
            if s.bc_weight > 0:
                keep, n_expert = self._bc_mask(batch, q_data.min(dim=0).values, q_new)
                mu = torch.tanh(mean)
                diff = (mu - action) * keep.unsqueeze(-1)
                losses["loss_bc"] = s.bc_weight * diff.pow(2).sum() / n_expert
                d_mean = d_mean + (2.0 * s.bc_weight / n_expert) * diff * (1.0 - mu.pow(2))

            grad_out = torch.zeros_like(out)
            grad_out[POLICY, :, :n_act] = d_mean
            grad_out[POLICY, :, n_act:] = d_log_std
            grad_out[VALUE, :, 0] = v_err / n
            grad_out[FIRST_Q:, :, 0] = q_err / n
            grads, _ = stacked_mlp.backward(grad_out, cache, self.norm_main)
            alpha_grad = None
            if s.learn_alpha:  # d/d log_alpha of -(log_alpha (log pi + target entropy)).mean()
                alpha_grad = -(log_prob + self.target_entropy).mean()
                losses["loss_alpha"] = self.log_alpha.detach() * alpha_grad
        return grads, losses, alpha_grad

    def update(self, batch: Batch) -> dict[str, float]:
        """One gradient step on all networks and the Polyak update of the target V (Algorithm 1)."""
        grads, losses, alpha_grad = self._gradients(batch)
        total = losses["loss_v"] + losses["loss_q"] + losses["loss_pi"] + losses.get("loss_bc", 0.0)
        check_finite(total, losses, self.updates)
        for p, g in zip(self.params, grads):
            p.grad = g
        self.opt.step()
        if self.alpha_opt is not None:
            assert alpha_grad is not None  # computed when the temperature is learned
            self.log_alpha.grad = alpha_grad.reshape(())
            self.alpha_opt.step()
        with torch.no_grad():
            for t, p in zip(self.target, self.params):
                t.lerp_(p[VALUE : VALUE + 1], self.settings.tau)
        self._policy_stale = True
        self.updates += 1
        return {k: float(v) for k, v in losses.items()}

    def state_dict(self) -> dict:
        return {
            "layout": LAYOUT,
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
        if state.get("layout") != LAYOUT:
            raise ValueError("checkpoint of an older fused-update layout; train it again or use the code it came from")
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
        self._policy_stale = True
