"""Ways to make the fast preset's SAC update cheaper, timed side by side in one run, at several network sizes.

The update is the fast preset's (agent/sac.py with twin critics, LayerNorm critics, a learned temperature and
behaviour cloning with a Q-filter; batch 128, obs 52, action 1, one CPU thread). The variants:

- `fused Adam`: the package's update as it is (torch.optim.Adam(fused=True));
- `foreach Adam` and `for-loop Adam`: the same update with Adam's other two implementations;
- `vmap critics`: the twin critics as one network, their weights stacked (torch.func.stack_module_state) and
  evaluated with torch.func.vmap;
- `bmm critics`: the same stacked weights evaluated with batched matrix products (torch.baddbmm);
- `compile <mode>`: torch.compile of the losses (forward and its autograd graph; the optimizers stay eager),
  in each mode; the compile time is printed beside it;
- `jax`: the same update written as one jitted JAX function with optax's Adam (needs `pip install jax optax`).

Rounds are interleaved and the best of each is kept (the machine's speed drifts between rounds); compare the
ratios, not the absolute figures, across machines. Also prints the matrix-product limit of each size: the update's
products at the GEMM rate measured here.

    python benchmarks/update_variants.py [--sizes 64,128,256] [--steps 300] [--rounds 3] [--no-compile] [--json F]
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from torch import nn

from prosthetic_grasp.agent.networks import QNetwork
from prosthetic_grasp.agent.replay_buffer import Batch
from prosthetic_grasp.agent.sac import SAC
from prosthetic_grasp.experiments.training.config import make_config
from prosthetic_grasp.experiments.training.trainer import sac_settings

sys.path.insert(0, str(Path(__file__).parent))
from machine import describe_machine, gemm_rate  # noqa: E402

N_OBS, N_ACT, BATCH = 52, 1, 128
COMPILE_MODES = ("default", "reduce-overhead", "max-autotune-no-cudagraphs")


def make_batch(seed: int = 0) -> Batch:
    """A fixed minibatch, half of it expert samples (so the Q-filtered cloning term does work)."""
    rng = np.random.default_rng(seed)
    f = np.float32
    return Batch(
        rng.standard_normal((BATCH, N_OBS)).astype(f), rng.uniform(-1, 1, (BATCH, N_ACT)).astype(f),
        (rng.uniform(size=BATCH) < 0.2).astype(f), rng.standard_normal((BATCH, N_OBS)).astype(f),
        np.zeros(BATCH, f), np.arange(BATCH) % 2 == 0,
    )  # fmt: skip


def fast_agent(hidden: int) -> SAC:
    return SAC(N_OBS, N_ACT, sac_settings(make_config(preset="fast", hidden=hidden)), seed=0)


class StackedCritics(nn.Module):
    """The critics of a QNetwork as one network: each layer's weights stacked along a leading critic axis.

    vmap: evaluated with torch.func.vmap over torch.func.functional_call; otherwise with torch.baddbmm.
    """

    def __init__(self, q: QNetwork, vmap: bool) -> None:
        super().__init__()
        params, _ = torch.func.stack_module_state(list(q.critics))
        self.names = list(params)
        self.stacked = nn.ParameterList(nn.Parameter(params[n].detach().clone()) for n in self.names)
        self.base = copy.deepcopy(q.critics[0]).to("meta")
        self.layer_norm = any(isinstance(m, nn.LayerNorm) for m in q.critics[0])
        self.vmap = vmap
        x = (torch.randn(4, q.critics[0][0].in_features - 1), torch.randn(4, 1))
        assert torch.allclose(self(*x), q(*x), atol=1e-5), "stacked critics differ from the critics they stack"

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, action], dim=-1)
        if self.vmap:
            def one(*ps: torch.Tensor) -> torch.Tensor:
                return torch.func.functional_call(self.base, dict(zip(self.names, ps)), (x,)).squeeze(-1)

            return torch.vmap(one)(*self.stacked)
        h = x.expand(len(self.stacked[0]), *x.shape)
        weights = list(self.stacked)
        for i in range(0, len(weights), 2):  # (weight, bias) per Linear, in order
            w, b = weights[i], weights[i + 1]
            h = torch.baddbmm(b.unsqueeze(1), h, w.transpose(1, 2))
            if i + 2 < len(weights):
                if self.layer_norm:
                    h = nn.functional.layer_norm(h, h.shape[-1:], eps=1e-5)
                h = torch.relu(h)
        return h.squeeze(-1)


def torch_variant(name: str, hidden: int) -> Callable[[Batch], object]:
    """An update function for a variant (the caller times its first calls: the compile time, where any)."""
    agent = fast_agent(hidden)
    lr = agent.settings.lr
    if name in ("foreach Adam", "for-loop Adam"):
        foreach = name == "foreach Adam"
        agent.v_opt = torch.optim.Adam(agent.value.parameters(), lr=lr, foreach=foreach)
        agent.q_opt = torch.optim.Adam(agent.q.parameters(), lr=lr, foreach=foreach)
        agent.pi_opt = torch.optim.Adam(agent.policy.parameters(), lr=lr, foreach=foreach)
    elif name in ("vmap critics", "bmm critics"):
        agent.q = StackedCritics(agent.q, vmap=name == "vmap critics")  # type: ignore[assignment]
        agent.q_opt = torch.optim.Adam(agent.q.parameters(), lr=lr, fused=True)
    elif name.startswith("compile "):
        agent.losses = torch.compile(agent.losses, mode=name.removeprefix("compile "))  # type: ignore[method-assign]
    return agent.update


def jax_update(hidden: int, batch: Batch) -> Callable[[], None]:
    """The fast preset's update as one jitted JAX step (twin LayerNorm critics, V and its target, learned
    temperature, Q-filtered cloning), with one optax Adam over every parameter (Adam is per parameter)."""
    import jax
    import jax.numpy as jnp
    import optax

    s = sac_settings(make_config(preset="fast", hidden=hidden))

    def init(key: jax.Array, sizes: list[int]) -> list[tuple[jax.Array, jax.Array]]:
        layers = []
        for n_in, n_out in zip(sizes[:-1], sizes[1:]):
            key, kw, kb = jax.random.split(key, 3)
            bound = 1 / math.sqrt(n_in)
            layers.append((jax.random.uniform(kw, (n_in, n_out), minval=-bound, maxval=bound),
                           jax.random.uniform(kb, (n_out,), minval=-bound, maxval=bound)))  # fmt: skip
        return layers

    def mlp(layers: list, x: jax.Array, ln: bool) -> jax.Array:
        for w, b in layers[:-1]:
            x = x @ w + b
            if ln:
                mu, var = x.mean(-1, keepdims=True), x.var(-1, keepdims=True)
                x = (x - mu) / jnp.sqrt(var + 1e-5)
            x = jax.nn.relu(x)
        w, b = layers[-1]
        return x @ w + b

    hid = [hidden] * s.layers
    keys = jax.random.split(jax.random.PRNGKey(0), 4)
    params = {"v": init(keys[0], [N_OBS, *hid, 1]), "q": [init(k, [N_OBS + N_ACT, *hid, 1]) for k in keys[1:3]],
              "pi": init(keys[3], [N_OBS, *hid, 2 * N_ACT]), "log_alpha": jnp.zeros(())}  # fmt: skip
    target = params["v"]
    opt = optax.adam(s.lr)
    opt_state = opt.init(params)
    obs, action, reward, next_obs, term, expert = (jnp.asarray(x) for x in batch)
    reward, not_done = reward * s.reward_scale, 1.0 - term

    def q_all(qs: list, o: jax.Array, a: jax.Array) -> jax.Array:
        x = jnp.concatenate([o, a], -1)
        return jnp.stack([mlp(q, x, True)[:, 0] for q in qs])

    def loss(p: dict, target: list, key: jax.Array) -> jax.Array:
        alpha = jnp.exp(jax.lax.stop_gradient(p["log_alpha"]))
        mean, log_std = jnp.split(mlp(p["pi"], obs, False), 2, -1)
        log_std = jnp.clip(log_std, -20.0, 2.0)
        noise = jax.random.normal(key, mean.shape)
        u = mean + jnp.exp(log_std) * noise
        log_prob = (-0.5 * noise**2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        log_prob -= (2.0 * (math.log(2.0) - u - jax.nn.softplus(-2.0 * u))).sum(-1)
        q_new = q_all(jax.lax.stop_gradient(p["q"]), obs, jnp.tanh(u)).min(0)
        loss_v = 0.5 * jnp.mean((mlp(p["v"], obs, True)[:, 0] - jax.lax.stop_gradient(q_new - alpha * log_prob)) ** 2)
        q_hat = jax.lax.stop_gradient(reward + s.gamma * not_done * mlp(target, next_obs, True)[:, 0])
        q_data = q_all(p["q"], obs, action)
        loss_q = (0.5 * ((q_data - q_hat) ** 2).mean(1)).sum()
        loss_pi = jnp.mean(alpha * log_prob - q_new)
        keep = expert & (jax.lax.stop_gradient(q_data.min(0)) > jax.lax.stop_gradient(q_new))
        bc = (((jnp.tanh(mean) - action) ** 2).sum(-1) * keep).sum() / jnp.maximum(expert.sum(), 1)
        loss_alpha = -jnp.mean(p["log_alpha"] * (jax.lax.stop_gradient(log_prob) + s.target_entropy))
        return loss_v + loss_q + loss_pi + s.bc_weight * bc + loss_alpha

    @jax.jit
    def step(p: dict, target: list, opt_state: object, key: jax.Array) -> tuple:
        key, sub = jax.random.split(key)
        grads = jax.grad(loss)(p, target, sub)
        updates, opt_state = opt.update(grads, opt_state, p)
        p = optax.apply_updates(p, updates)
        target = jax.tree.map(lambda t, v: (1 - s.tau) * t + s.tau * v, target, p["v"])
        return p, target, opt_state, key

    state = [params, target, opt_state, jax.random.PRNGKey(1)]

    def run() -> None:
        state[:] = step(*state)

    def block() -> None:
        jax.block_until_ready(state[0])

    run.block = block  # type: ignore[attr-defined]
    return run


def rate(fn: Callable[[], object], steps: int, block: Callable[[], None] | None = None) -> float:
    t0 = time.perf_counter()
    for _ in range(steps):
        fn()
    if block is not None:
        block()
    return steps / (time.perf_counter() - t0)


def matmul_limit(hidden: int) -> float:
    """Updates/s that the update's matrix products alone allow, at the GEMM rate measured for this size.

    Products: V, both critics on the data and the policy, forward and backward (x3); both critics on the policy's
    action, forward and backward to the action only (x2); the target V forward (x1)."""
    fwd = lambda n_in, n_out: 2 * BATCH * (n_in * hidden + hidden * hidden + hidden * n_out)  # noqa: E731
    v, q, pi = fwd(N_OBS, 1), fwd(N_OBS + N_ACT, 1), fwd(N_OBS, 2 * N_ACT)
    flops = 3 * (v + 2 * q + pi) + 2 * 2 * q + v
    return gemm_rate(BATCH, hidden) / flops


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="64,128,256", help="hidden units per layer (2 layers), comma-separated")
    p.add_argument("--steps", type=int, default=300, help="timed updates per variant and round")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--compile-sizes", default="128", help="sizes at which torch.compile is timed (slow to build)")
    p.add_argument("--no-compile", action="store_true")
    p.add_argument("--json", type=Path, help="also write the figures here")
    args = p.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    batch = make_batch()
    sizes = [int(x) for x in args.sizes.split(",")]
    compile_sizes = set() if args.no_compile else {int(x) for x in args.compile_sizes.split(",")}
    os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
    try:
        import jax

        jax.config.update("jax_platforms", "cpu")
        have_jax = True
    except ImportError:
        have_jax = False
    names = ["fused Adam", "foreach Adam", "for-loop Adam", "vmap critics", "bmm critics"]
    results: dict[int, dict[str, dict[str, float]]] = {}
    for hidden in sizes:
        variants = names + ([f"compile {m}" for m in COMPILE_MODES] if hidden in compile_sizes else [])
        fns: dict[str, tuple[Callable[[], object], Callable[[], None] | None]] = {}
        built: dict[str, float] = {}
        for name in variants:
            update = torch_variant(name, hidden)
            t0 = time.perf_counter()
            for _ in range(3):  # the first calls build what compiles
                update(batch)
            built[name] = time.perf_counter() - t0
            fns[name] = ((lambda u=update: u(batch)), None)
        if have_jax:
            run = jax_update(hidden, batch)
            t0 = time.perf_counter()
            run()
            run.block()  # type: ignore[attr-defined]
            built["jax"] = time.perf_counter() - t0
            fns["jax"] = (run, run.block)  # type: ignore[attr-defined]
        best = dict.fromkeys(fns, 0.0)
        for _ in range(args.rounds):
            for name, (fn, block) in fns.items():
                rate(fn, 20, block)
                best[name] = max(best[name], rate(fn, args.steps, block))
        limit = matmul_limit(hidden)
        results[hidden] = {n: {"steps_per_s": best[n], "first_calls_s": built[n]} for n in fns}
        results[hidden]["matmul limit"] = {"steps_per_s": limit, "first_calls_s": 0.0}
    print(f"machine: {describe_machine()}, one thread")
    print("command: python benchmarks/update_variants.py " + " ".join(sys.argv[1:]))
    if not have_jax:
        print("jax: not installed (pip install jax optax), not timed")
    for hidden, rows in results.items():
        base = rows["fused Adam"]["steps_per_s"]
        print(f"\n2 x {hidden} units, batch {BATCH} (best of {args.rounds} rounds of {args.steps} updates)")
        print(f"{'variant':32s} {'updates/s':>10s} {'vs fused Adam':>14s} {'first 3 calls':>14s}")
        for name, r in rows.items():
            print(f"{name:32s} {r['steps_per_s']:10.1f} {r['steps_per_s'] / base:13.2f}x {r['first_calls_s']:13.1f}s")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        meta = {"machine": describe_machine(), "torch": torch.__version__, "command": sys.argv[1:]}
        args.json.write_text(json.dumps({**meta, "sizes": {str(h): r for h, r in results.items()}}, indent=1) + "\n")


if __name__ == "__main__":
    main()
