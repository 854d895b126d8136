"""The SAC update: eqs. (1)-(4) on a tiny case, targets, and divergence."""

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import make_batch, sac_settings

from prosthetic_grasp.agent.sac import SAC, TrainingDivergedError

_batch = make_batch


def _np_mlp(net, x):
    """Forward pass of an nn.Sequential of Linear/ReLU layers in NumPy."""
    for layer in net:
        if isinstance(layer, torch.nn.Linear):
            x = x @ layer.weight.detach().numpy().T + layer.bias.detach().numpy()
        else:
            x = np.maximum(x, 0.0)
    return x


@pytest.mark.parametrize("reward_scale", [1.0, 5.0])
def test_losses_equal_hand_computed_values(reward_scale):
    torch.manual_seed(0)
    sac = SAC(3, 1, sac_settings(hidden=4, layers=1, reward_scale=reward_scale, gamma=0.9))
    batch = _batch()
    sac.generator.manual_seed(123)
    losses = sac.losses(batch)
    noise = torch.randn(4, 1, generator=torch.Generator().manual_seed(123)).numpy()  # the policy's draw

    s, a, r, s2, term = batch[:5]
    mean, log_std = np.split(_np_mlp(sac.policy.trunk, s), 2, axis=1)
    log_std = np.clip(log_std, -20, 2)
    u = mean + np.exp(log_std) * noise
    new_a = np.tanh(u)
    log_pi = (-0.5 * noise**2 - log_std - 0.5 * math.log(2 * math.pi) - np.log(1 - np.tanh(u) ** 2)).sum(1)
    q_new = _np_mlp(sac.q.critics[0], np.concatenate([s, new_a], 1))[:, 0]
    v = _np_mlp(sac.value.net, s)[:, 0]
    v_next = _np_mlp(sac.value_target.net, s2)[:, 0]
    q = _np_mlp(sac.q.critics[0], np.concatenate([s, a], 1))[:, 0]

    expected_v = np.mean(0.5 * (v - (q_new - log_pi)) ** 2)  # eq. (1)
    q_hat = reward_scale * r + 0.9 * (1 - term) * v_next  # eq. (3)
    expected_q = np.mean(0.5 * (q - q_hat) ** 2)  # eq. (2)
    expected_pi = np.mean(log_pi - q_new)  # eq. (4) up to log Z
    assert float(losses["loss_v"].detach()) == pytest.approx(expected_v, rel=1e-4, abs=1e-6)
    assert float(losses["loss_q"].detach()) == pytest.approx(expected_q, rel=1e-4, abs=1e-6)
    assert float(losses["loss_pi"].detach()) == pytest.approx(expected_pi, rel=1e-4, abs=1e-6)


def test_termination_stops_bootstrapping_but_truncation_does_not():
    torch.manual_seed(0)
    sac = SAC(3, 1, sac_settings(hidden=8, layers=1))
    with torch.no_grad():
        for p in sac.value_target.parameters():
            p.zero_()
        sac.value_target.net[-1].bias.fill_(10.0)  # V_target(s') = 10 everywhere
        for p in sac.q.parameters():
            p.zero_()  # Q = 0, so loss_q = 0.5 mean(q_hat^2)
    batch = _batch(terminated=[1, 1, 0, 0])._replace(reward=np.zeros(4, np.float32))
    loss_q = float(sac.losses(batch)["loss_q"].detach())
    assert loss_q == pytest.approx(0.5 * (0 + 0 + 9.9**2 + 9.9**2) / 4, rel=1e-5)


def test_update_moves_each_network_and_polyak_averages_the_target():
    torch.manual_seed(0)
    sac = SAC(3, 1, sac_settings(hidden=8, layers=1, tau=0.25))
    before = {k: [p.detach().clone() for p in getattr(sac, k).parameters()] for k in ("value", "q", "policy")}
    target_before = [p.detach().clone() for p in sac.value_target.parameters()]
    sac.update(_batch())
    for key, params in before.items():
        assert any(not torch.equal(a, b) for a, b in zip(params, getattr(sac, key).parameters())), key
    for t_old, t_new, v in zip(target_before, sac.value_target.parameters(), sac.value.parameters()):
        torch.testing.assert_close(t_new, 0.75 * t_old + 0.25 * v.detach())


def test_policy_loss_does_not_change_q():
    torch.manual_seed(0)
    sac = SAC(3, 1, sac_settings(hidden=8, layers=1))
    losses = sac.losses(_batch())
    grads = torch.autograd.grad(losses["loss_pi"], list(sac.q.parameters()), allow_unused=True)
    assert all(g is None for g in grads)


@pytest.mark.parametrize("twin_q,learn_alpha", [(True, False), (True, True), (False, True)])
def test_modern_variants_update_and_learn_alpha(twin_q, learn_alpha):
    torch.manual_seed(0)
    sac = SAC(3, 1, sac_settings(hidden=8, layers=1, twin_q=twin_q, learn_alpha=learn_alpha))
    assert len(sac.q.critics) == (2 if twin_q else 1)
    out = sac.update(_batch())
    assert all(math.isfinite(v) for v in out.values())
    assert (sac.alpha != 1.0) == learn_alpha


def test_non_finite_loss_raises_a_named_error():
    sac = SAC(3, 1, sac_settings(hidden=8, layers=1))
    batch = _batch()._replace(reward=np.full(4, np.nan, np.float32))
    with pytest.raises(TrainingDivergedError, match="non-finite"):
        sac.update(batch)


def test_state_dict_round_trip_continues_identically():
    a = SAC(3, 1, sac_settings(hidden=16, layers=2, twin_q=True, critic_layer_norm=True, bc_weight=1.0), seed=1)
    for i in range(3):
        a.update(_batch(seed=i, n_expert=2))
    b = SAC(3, 1, sac_settings(hidden=16, layers=2, twin_q=True, critic_layer_norm=True, bc_weight=1.0), seed=99)
    b.load_state_dict(a.state_dict())
    for i in range(3, 6):
        assert a.update(_batch(seed=i, n_expert=2)) == b.update(_batch(seed=i, n_expert=2))


def test_a_checkpoint_of_the_stacked_update_of_0_3_continues_with_the_same_maths():
    """tests/data/fused_agent_0.3.0.pt: 0.3.0's stacked update (twin Q, learned alpha, LayerNorm, BC) after four
    updates, with its next three updates' losses; this SAC loads it and computes the same ones."""
    saved = torch.load(Path(__file__).parent / "data" / "fused_agent_0.3.0.pt", weights_only=False)
    settings = {**saved["settings"], "target_entropy": -1.0}  # None meant -n_act in 0.3.0
    agent = SAC(3, 1, sac_settings(**settings), seed=99)
    agent.load_state_dict(saved["agent"])
    obs = np.array([0.3, -0.2, 0.5], np.float32)
    np.testing.assert_allclose(agent.act(obs, deterministic=True), saved["expected"]["act"], rtol=1e-5)
    for i, expected in enumerate(saved["expected"]["next"]):
        out = agent.update(_batch(16, 3, 10 + i, terminated=np.arange(16) % 5 == 0, n_expert=6))
        for key, value in expected.items():
            assert out[key] == pytest.approx(value, rel=1e-4, abs=1e-6), (i, key)


def test_a_critic_ensemble_takes_the_value_target_from_two_of_its_critics_and_the_policy_from_all():
    torch.manual_seed(0)
    sac = SAC(3, 1, sac_settings(hidden=8, layers=1, critic_ensemble=5, twin_q=True))
    assert len(sac.q.critics) == 5
    batch = _batch(n=16)
    state = sac.generator.get_state()
    before = float(sac.losses(batch)["loss_pi"].detach())
    for critic in sac.q.critics:  # the policy loss reads the mean of all five: each one's output moves it
        with torch.no_grad():
            critic[-1].bias += 1.0
        sac.generator.set_state(state)  # the same action noise and drawn pair
        after = float(sac.losses(batch)["loss_pi"].detach())
        assert after == pytest.approx(before - 1.0 / 5, abs=1e-5)
        before = after
    losses = sac.losses(batch)
    assert all(g is None for g in torch.autograd.grad(losses["loss_pi"], list(sac.q.parameters()), allow_unused=True))
    out = sac.update(batch)
    assert all(math.isfinite(v) for v in out.values())


def test_crossq_batch_renormalizes_the_critics_and_keeps_no_target():
    from prosthetic_grasp.agent.networks import BatchRenorm1d

    torch.manual_seed(0)
    sac = SAC(3, 1, sac_settings(hidden=8, layers=1, crossq=True, twin_q=True))
    assert any(isinstance(m, BatchRenorm1d) for m in sac.value.net) and any(
        isinstance(m, BatchRenorm1d) for m in sac.q.critics[0])
    assert not any(isinstance(m, BatchRenorm1d) for m in sac.policy.trunk)  # the policy acts as before
    target = [p.detach().clone() for p in sac.value_target.parameters()]
    for seed in range(3):
        out = sac.update(_batch(n=16, seed=seed))
        assert all(math.isfinite(v) for v in out.values())
    assert all(torch.equal(a, b) for a, b in zip(target, sac.value_target.parameters()))  # never Polyak-averaged
    norm = sac.value.net[1]
    assert int(norm.steps) == 3 and not torch.equal(norm.running_mean, torch.zeros_like(norm.running_mean))


def test_batch_renorm_is_batch_norm_in_warm_up_and_the_running_statistics_in_evaluation():
    from prosthetic_grasp.agent.networks import BatchRenorm1d

    torch.manual_seed(0)
    norm, x = BatchRenorm1d(4, warmup=2), torch.randn(64, 4) * 3 + 1
    y = norm(x)
    torch.testing.assert_close(y, (x - x.mean(0)) / (x.var(0, unbiased=False) + norm.eps).sqrt())
    norm.eval()
    torch.testing.assert_close(norm(x), (x - norm.running_mean) / (norm.running_var + norm.eps).sqrt())
