"""Networks of Soft Actor-Critic (paper II-B): state value V, action value Q, tanh-squashed Gaussian policy."""

from __future__ import annotations

import math

import torch
from torch import nn

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # as in Haarnoja et al.'s implementation
LN_EPS = 1e-5


class BF16Linear(nn.Linear):
    """A Linear layer whose product runs in bfloat16 (AMX or AVX512-BF16); the bias and output stay float32."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return nn.functional.linear(x.to(torch.bfloat16), self.weight.to(torch.bfloat16)).float() + self.bias


def mlp(
    n_in: int, n_out: int, hidden: int, layers: int, layer_norm: bool = False, bf16: bool = False
) -> nn.Sequential:
    """`layers` hidden layers of `hidden` ReLU units: Linear -> [LayerNorm] -> ReLU.

    layer_norm: normalize each hidden pre-activation (no affine parameters: the next Linear absorbs them).
    bf16: the hidden-to-hidden products in bfloat16 (the first and last layers stay float32).
    """
    dims = [n_in] + [hidden] * layers
    mods: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
        mods.append(BF16Linear(a, b) if bf16 and i > 0 else nn.Linear(a, b))
        if layer_norm:
            mods.append(nn.LayerNorm(b, eps=LN_EPS, elementwise_affine=False))
        mods.append(nn.ReLU())
    mods.append(nn.Linear(dims[-1], n_out))
    return nn.Sequential(*mods)


class ValueNetwork(nn.Module):
    """V_psi(s)."""

    def __init__(self, n_obs: int, hidden: int, layers: int, layer_norm: bool = False,
                 bf16: bool = False) -> None:  # fmt: skip
        super().__init__()
        self.net = mlp(n_obs, 1, hidden, layers, layer_norm, bf16)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs).squeeze(-1)


class QNetwork(nn.Module):
    """Q_theta(s, a); with n_critics = 2, two independent critics evaluated together (clipped double Q)."""

    def __init__(self, n_obs: int, n_act: int, hidden: int, layers: int, n_critics: int = 1,
                 layer_norm: bool = False, bf16: bool = False) -> None:  # fmt: skip
        super().__init__()
        self.critics = nn.ModuleList(mlp(n_obs + n_act, 1, hidden, layers, layer_norm, bf16) for _ in range(n_critics))

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Shape (n_critics, batch)."""
        x = torch.cat([obs, action], dim=-1)
        return torch.stack([q(x).squeeze(-1) for q in self.critics])


def squashed_sample(
    mean: torch.Tensor, log_std: torch.Tensor, noise: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """tanh(mean + std * noise) and its log-probability under the tanh-squashed Gaussian."""
    u = mean + log_std.exp() * noise
    log_prob = (-0.5 * noise.pow(2) - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
    # log(1 - tanh(u)^2) written stably: 2 (log 2 - u - softplus(-2u)).
    log_prob = log_prob - (2.0 * (math.log(2.0) - u - nn.functional.softplus(-2.0 * u))).sum(-1)
    return torch.tanh(u), log_prob


class TanhGaussianPolicy(nn.Module):
    """pi_phi(a|s): a Gaussian in pre-squash space, squashed by tanh into [-1, 1]."""

    def __init__(self, n_obs: int, n_act: int, hidden: int, layers: int, bf16: bool = False) -> None:
        super().__init__()
        self.trunk = mlp(n_obs, 2 * n_act, hidden, layers, bf16=bf16)
        self.n_act = n_act

    def distribution(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and log standard deviation before the squash."""
        mean, log_std = self.trunk(obs).chunk(2, dim=-1)
        return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def sample(self, obs: torch.Tensor, generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterized action and its log-probability (with the tanh change of variables)."""
        mean, log_std = self.distribution(obs)
        return squashed_sample(mean, log_std, torch.randn(mean.shape, generator=generator))

    def mean_action(self, obs: torch.Tensor) -> torch.Tensor:
        """The deterministic action used in tests: tanh of the mean."""
        mean, _ = self.distribution(obs)
        return torch.tanh(mean)
