"""Stacked MLPs: several same-shaped networks evaluated as one batched matmul per layer, with a hand-written
backward pass.

Weights are (n_nets, in, out) tensors and biases (n_nets, 1, out); inputs are (n_nets, batch, in). Hidden
layers are Linear -> [LayerNorm] -> ReLU; the LayerNorm (no affine parameters, as the next Linear absorbs
them) applies to nets `norm_from` onwards only. Layers listed in `low` multiply in bfloat16 (AMX or
AVX512-BF16) and accumulate in float32; everything else is float32.

Writing the backward pass by hand, instead of recording an autograd graph, removes most of the per-operation
overhead that dominates an update of these small networks on a CPU (see docs/benchmarks.md).
"""

from __future__ import annotations

from typing import NamedTuple

import torch

Layers = list[tuple[torch.Tensor, torch.Tensor]]
LN_EPS = 1e-5


class Cache(NamedTuple):
    """What the backward pass needs from a forward pass."""

    inputs: list[torch.Tensor]  # the input of each Linear, in the dtype it was multiplied in
    weights: list[torch.Tensor]  # each Linear's weight, in the dtype it was multiplied in
    hidden: list[torch.Tensor]  # each hidden layer's ReLU output (float32)
    normed: list[torch.Tensor | None]  # each hidden layer's normalized pre-activation of nets norm_from..
    rstd: list[torch.Tensor | None]  # and its 1 / std


def cast_weights(layers: Layers, low: frozenset[int]) -> list[torch.Tensor]:
    """Each layer's weight in the dtype its product runs in."""
    return [w.to(torch.bfloat16) if i in low else w for i, (w, _) in enumerate(layers)]


def _matmul(x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    out = torch.bmm(x.to(w.dtype), w)
    return out if out.dtype == torch.float32 else out.float()


def forward(
    x: torch.Tensor, layers: Layers, weights: list[torch.Tensor], norm_from: int | None = None
) -> tuple[torch.Tensor, Cache]:
    """Outputs (n_nets, batch, out) and the cache for `backward`; `weights` from `cast_weights`."""
    cache = Cache([], weights, [], [], [])
    last = len(layers) - 1
    for i, ((_, b), w) in enumerate(zip(layers, weights)):
        inp = x.to(w.dtype)
        cache.inputs.append(inp)
        z = torch.baddbmm(b, inp, w) if w.dtype == torch.float32 else _matmul(inp, w) + b
        if i == last:
            return z, cache
        normed = rstd = None
        if norm_from is not None:
            normed, _, rstd = torch.native_layer_norm(z[norm_from:], z.shape[-1:], None, None, LN_EPS)
            z = torch.cat([z[:norm_from], normed]) if norm_from else normed
        x = torch.relu(z)
        cache.hidden.append(x)
        cache.normed.append(normed)
        cache.rstd.append(rstd)
    raise ValueError("no layers")


def backward(
    grad_out: torch.Tensor,
    cache: Cache,
    norm_from: int | None = None,
    weight_grads: bool = True,
    input_grad: bool = False,
) -> tuple[list[torch.Tensor], torch.Tensor | None]:
    """Gradients [w0, b0, w1, b1, ...] (empty unless `weight_grads`) and, if asked, that of the input."""
    g = grad_out
    grads: list[torch.Tensor] = []
    for i in range(len(cache.weights) - 1, -1, -1):
        w = cache.weights[i]
        gl = g.to(w.dtype)
        if weight_grads:
            grads[:0] = [_matmul(cache.inputs[i].transpose(1, 2), gl), g.sum(1, keepdim=True)]
        if i == 0:
            return grads, _matmul(gl, w.transpose(1, 2)) if input_grad else None
        g = _matmul(gl, w.transpose(1, 2))
        g = torch.ops.aten.threshold_backward(g, cache.hidden[i - 1], 0)
        if norm_from is not None:
            y, rstd, gn = cache.normed[i - 1], cache.rstd[i - 1], g[norm_from:]
            assert y is not None and rstd is not None  # the forward pass normalized this layer
            gn = rstd * (gn - gn.mean(-1, keepdim=True) - y * (gn * y).mean(-1, keepdim=True))
            g = torch.cat([g[:norm_from], gn]) if norm_from else gn
    raise ValueError("no layers")


def reference_forward(x: torch.Tensor, layers: Layers, norm_from: int | None = None) -> torch.Tensor:
    """The same forward pass in plain differentiable float32 operations (the check of `backward`)."""
    for i, (w, b) in enumerate(layers):
        x = torch.baddbmm(b, x, w)
        if i < len(layers) - 1:
            if norm_from is not None:
                normed = torch.nn.functional.layer_norm(x[norm_from:], x.shape[-1:], eps=LN_EPS)
                x = torch.cat([x[:norm_from], normed]) if norm_from else normed
            x = torch.relu(x)
    return x
