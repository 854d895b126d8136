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


class BatchRenorm1d(nn.Module):
    """Batch renormalization (Ioffe 2017), as CrossQ's critics use it (Bhatt et al., ICLR 2024): in training, a
    batch is normalized by its own statistics, corrected towards the running ones by r and d clipped to
    [1 / r_max, r_max] and [-d_max, d_max] (after `warmup` updates; plain batch norm before); in evaluation, by the
    running statistics alone. No affine parameters: the next Linear absorbs them."""

    running_mean: torch.Tensor
    running_var: torch.Tensor
    steps: torch.Tensor

    def __init__(self, n: int, momentum: float = 0.01, r_max: float = 3.0, d_max: float = 5.0,
                 warmup: int = 10_000, eps: float = 1e-3) -> None:  # fmt: skip
        super().__init__()
        self.momentum, self.r_max, self.d_max, self.warmup, self.eps = momentum, r_max, d_max, warmup, eps
        self.register_buffer("running_mean", torch.zeros(n))
        self.register_buffer("running_var", torch.ones(n))
        self.register_buffer("steps", torch.zeros((), dtype=torch.long))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training:
            return (x - self.running_mean) / (self.running_var + self.eps).sqrt()
        mean, var = x.mean(0), x.var(0, unbiased=False)
        std, running_std = (var + self.eps).sqrt(), (self.running_var + self.eps).sqrt()
        y = (x - mean) / std
        if int(self.steps) >= self.warmup:
            r = (std.detach() / running_std).clamp(1 / self.r_max, self.r_max)
            d = ((mean.detach() - self.running_mean) / running_std).clamp(-self.d_max, self.d_max)
            y = y * r + d
        with torch.no_grad():
            self.running_mean.lerp_(mean, self.momentum)
            self.running_var.lerp_(var, self.momentum)
            self.steps += 1
        return y


def mlp(
    n_in: int, n_out: int, hidden: int, layers: int, layer_norm: bool = False, bf16: bool = False,
    batch_renorm: bool = False,
) -> nn.Sequential:  # fmt: skip
    """`layers` hidden layers of `hidden` ReLU units: Linear -> [LayerNorm or BatchRenorm] -> ReLU.

    layer_norm: normalize each hidden pre-activation (no affine parameters: the next Linear absorbs them).
    bf16: the hidden-to-hidden products in bfloat16 (the first and last layers stay float32).
    batch_renorm: batch-renormalize each hidden pre-activation instead (CrossQ's critics).
    """
    dims = [n_in] + [hidden] * layers
    mods: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
        mods.append(BF16Linear(a, b) if bf16 and i > 0 else nn.Linear(a, b))
        if batch_renorm:
            mods.append(BatchRenorm1d(b))
        elif layer_norm:
            mods.append(nn.LayerNorm(b, eps=LN_EPS, elementwise_affine=False))
        mods.append(nn.ReLU())
    mods.append(nn.Linear(dims[-1], n_out))
    return nn.Sequential(*mods)


class ValueNetwork(nn.Module):
    """V_psi(s)."""

    def __init__(self, n_obs: int, hidden: int, layers: int, layer_norm: bool = False,
                 bf16: bool = False, batch_renorm: bool = False) -> None:  # fmt: skip
        super().__init__()
        self.net = mlp(n_obs, 1, hidden, layers, layer_norm, bf16, batch_renorm)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs).squeeze(-1)


class QNetwork(nn.Module):
    """Q_theta(s, a); with n_critics = 2, two independent critics evaluated together (clipped double Q); more,
    an ensemble."""

    def __init__(self, n_obs: int, n_act: int, hidden: int, layers: int, n_critics: int = 1,
                 layer_norm: bool = False, bf16: bool = False, batch_renorm: bool = False) -> None:  # fmt: skip
        super().__init__()
        self.critics = nn.ModuleList(mlp(n_obs + n_act, 1, hidden, layers, layer_norm, bf16, batch_renorm)
                                     for _ in range(n_critics))  # fmt: skip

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
