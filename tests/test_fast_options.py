"""The options beyond the paper: twin critics with LayerNorm, the Q-filtered behaviour cloning and its gradients,
bfloat16, expert-state starts, the fast preset, and the refusals of options that cannot work together."""

import itertools

import numpy as np
import pytest
import torch
from conftest import make_batch, sac_settings

from prosthetic_grasp.agent.sac import SAC, q_filter
from prosthetic_grasp.cli import main
from prosthetic_grasp.experiments.training import config as config_module
from prosthetic_grasp.experiments.training.config import ConfigError, make_config
from prosthetic_grasp.experiments.training.trainer import Trainer


def _batch(n=16, n_obs=3, seed=0, n_expert=6):
    return make_batch(n, n_obs, seed, terminated=np.arange(n) % 5 == 0, n_expert=n_expert)


@pytest.mark.parametrize("twin_q,bc", list(itertools.product([False, True], repeat=2)))
def test_layer_norm_and_bc_are_where_the_paper_update_adds_them(twin_q, bc):
    torch.manual_seed(0)
    plain = SAC(3, 1, sac_settings(hidden=16, layers=2, twin_q=twin_q), seed=3)
    torch.manual_seed(0)
    agent = SAC(3, 1, sac_settings(hidden=16, layers=2, twin_q=twin_q, critic_layer_norm=True,
                                  bc_weight=2.0 if bc else 0.0), seed=3)  # fmt: skip
    # LayerNorm sits in every hidden layer of V, its target and Q, never in the policy; no new parameters.
    for net in (agent.value.net, agent.value_target.net, *agent.q.critics):
        assert sum(isinstance(m, torch.nn.LayerNorm) for m in net) == 2
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in agent.policy.trunk)
    assert [p.shape for p in agent.q.parameters()] == [p.shape for p in plain.q.parameters()]
    losses = agent.losses(_batch(seed=10))
    assert ("loss_bc" in losses) == bc
    if bc:  # behaviour cloning reaches the policy only
        grads = torch.autograd.grad(losses["loss_bc"], list(agent.q.parameters()) + list(agent.value.parameters()),
                                    allow_unused=True)  # fmt: skip
        assert all(g is None for g in grads)


def test_the_correction_penalty_pulls_the_mean_towards_zero_and_reaches_only_the_policy():
    agent = SAC(3, 1, sac_settings(hidden=16, layers=2, correction_weight=2.0), seed=0)
    batch = _batch(seed=10)
    losses = agent.losses(batch)
    with torch.no_grad():
        mean = agent.policy.trunk(torch.as_tensor(batch.obs)).chunk(2, dim=-1)[0]
    assert float(losses["loss_correction"].detach()) == pytest.approx(
        float(2.0 * torch.tanh(mean).pow(2).sum(-1).mean()), rel=1e-5)
    grads = torch.autograd.grad(losses["loss_correction"], list(agent.q.parameters()), allow_unused=True)
    assert all(g is None for g in grads)
    assert "loss_correction" not in SAC(3, 1, sac_settings(hidden=16, layers=2), seed=0).losses(batch)
    with pytest.raises(ConfigError, match="correction_weight=1.0 pulls a residual's correction"):
        make_config(correction_weight=1.0)


def test_q_filter_clones_only_expert_samples_that_q_prefers():
    agent = SAC(3, 1, sac_settings(hidden=16, layers=2, bc_weight=1.0), seed=0)
    for i in range(5):
        agent.update(_batch(seed=i))
    assert float(agent.losses(_batch(seed=20, n_expert=0))["loss_bc"].detach()) == 0.0
    batch = _batch(seed=20, n_expert=16)
    q_demo = torch.tensor([0.0, 2.0, 0.0, 2.0])
    q_policy = torch.tensor([1.0, 1.0, 1.0, 1.0])
    keep, n_expert = q_filter(batch._replace(expert=np.array([True, True, False, True])), q_demo, q_policy)
    assert keep.tolist() == [False, True, False, True] and n_expert == 3.0
    # The loss: squared error of the kept samples' mean action, over the expert count.
    with torch.no_grad():
        obs, action = torch.as_tensor(batch.obs), torch.as_tensor(batch.action)
        mu = torch.tanh(agent.policy.distribution(obs)[0])
        q_data = agent.q(obs, action).min(0).values
    state = agent.generator.get_state()
    losses = agent.losses(batch)
    agent.generator.set_state(state)
    new_action, _ = agent.policy.sample(obs, agent.generator)
    q_new = agent.q(obs, new_action).min(0).values.detach()
    kept = q_data > q_new
    expected = ((mu - action).pow(2).sum(-1) * kept).sum() / 16
    assert float(losses["loss_bc"].detach()) == pytest.approx(float(expected), rel=1e-5)


@pytest.mark.skipif(not config_module.bf16_supported(), reason="this CPU has no native bfloat16")
def test_bf16_gradients_stay_close_to_float32():
    kwargs = dict(hidden=64, layers=2, reward_scale=5.0, twin_q=True)
    torch.manual_seed(0)  # the networks' initialization draws from the global generator
    exact = SAC(8, 1, sac_settings(**kwargs), seed=1)
    torch.manual_seed(0)
    low = SAC(8, 1, sac_settings(bf16=True, **kwargs), seed=1)
    batch = _batch(n=64, n_obs=8, seed=3)
    l32, l16 = exact.losses(batch), low.losses(batch)
    total = lambda losses: losses["loss_v"] + losses["loss_q"] + losses["loss_pi"]  # noqa: E731
    params = lambda a: [p for net in (a.value, a.q, a.policy) for p in net.parameters()]  # noqa: E731
    g32 = torch.autograd.grad(total(l32), params(exact))
    g16 = torch.autograd.grad(total(l16), params(low))
    n_critic = len(list(exact.value.parameters())) + len(list(exact.q.parameters()))
    for i, (a, b) in enumerate(zip(g32, g16)):
        # The policy's gradient passes through bfloat16 products of Q and then of the policy: about 2x the error.
        assert float((a - b).norm() / (a.norm() + 1e-12)) < (0.05 if i < n_critic else 0.1), i
    assert float(l16["loss_q"].detach()) == pytest.approx(float(l32["loss_q"].detach()), rel=0.02)


SMALL = dict(
    frames=500, learning_starts=100, epoch_frames=100, test_every_epochs=2, test_episodes=1,
    checkpoint_every_epochs=2, buffer_size=5000, hidden=32, batch_size=32,
)  # fmt: skip
FAST = dict(twin_q=True, learn_alpha=True, critic_layer_norm=True, bc_weight=1.0, expert_starts=1.0)


def test_expert_starts_hand_over_before_the_grasp_and_fill_the_expert_buffer(tmp_path):
    t = Trainer(make_config(seed=2, **SMALL, expert_starts=1.0), tmp_path / "run")
    lead = t.agent_stream.expert_lead
    assert t.expert.critical_distance <= lead <= 1.0
    t.collector.collect(agent=True)
    # The expert led (into D') until the hand came within the drawn distance; then the agent took one step.
    led = t.expert_buffer.size
    assert led >= 1 and t.rollout_buffer.size == 1 and t.agent_stream.env._steps == led + 1
    np.testing.assert_array_equal(t.rollout_buffer.obs[0], t.expert_buffer.next_obs[led - 1])
    assert t.agent_stream.expert_lead == 0.0
    # Without the option no episode is led.
    plain = Trainer(make_config(seed=2, **SMALL), tmp_path / "plain")
    plain.collector.collect(agent=True)
    assert plain.expert_buffer.size == 0 and plain.rollout_buffer.size == 1


def test_fast_options_resume_bit_for_bit(tmp_path, monkeypatch):
    full = Trainer(make_config(seed=1, **SMALL, **FAST), tmp_path / "full")
    full.run(progress=False)
    first = Trainer(make_config(seed=1, **SMALL, **FAST), tmp_path / "split")
    collect = first.collector.collect

    def interrupted(*args, **kwargs):
        if first.frames == 250:
            raise KeyboardInterrupt
        collect(*args, **kwargs)

    monkeypatch.setattr(first.collector, "collect", interrupted)
    with pytest.raises(KeyboardInterrupt):
        first.run(progress=False)
    second = Trainer(make_config(seed=1, **SMALL, **FAST), tmp_path / "split")
    assert second.resume() and second.frames == 200
    second.run(progress=False)
    for key in ("policy", "value", "value_target", "q"):
        for a, b in zip(getattr(full.agent, key).parameters(), getattr(second.agent, key).parameters()):
            assert torch.equal(a, b), key
    assert full.expert_buffer.size == second.expert_buffer.size


@pytest.mark.parametrize(
    "flags,needle",
    [
        (["--bc-weight", "1", "--beta", "0"], "bc_weight=1.0 clones the expert samples"),
        (["--expert-starts", "1.5"], "expert_starts=1.5"),
        (["--bc-weight=-1"], "bc_weight=-1.0"),
        (["--gradient-steps", "0"], "gradient_steps=0"),
    ],
)
def test_options_that_cannot_work_together_are_refused(tmp_path, capsys, flags, needle):
    out = tmp_path / "run"
    assert main(["train", "--no-progress", "--out", str(out), *flags]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_bf16_on_a_cpu_without_it_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(config_module, "bf16_supported", lambda: False)
    assert main(["train", "--no-progress", "--out", str(tmp_path / "run"), "--bf16"]) == 2
    err = capsys.readouterr().err
    assert "bf16 needs a CPU with AVX512-BF16 or AMX" in err and len(err.strip().splitlines()) == 1


def test_best_policy_ties_in_success_go_to_the_higher_return(tmp_path, monkeypatch):
    from prosthetic_grasp.experiments.training.records.best_policy import BestPolicy

    t = Trainer(make_config(seed=0, **SMALL), tmp_path / "run")
    t.records = [BestPolicy()]
    results = iter([(30.0, 1.0), (20.0, 1.0), (42.0, 1.0), (43.0, 0.9)])  # (return, success) of four tests
    monkeypatch.setattr(t, "test", lambda: next(results))
    kept = []
    monkeypatch.setattr(t, "save_policy", lambda path: kept.append(t.best_test_return))
    for epoch in range(4):
        t.record_test(epoch)
    assert kept == [30.0, 42.0]  # the first test, then the tie with a higher return; never a lower success


@pytest.mark.slow
def test_the_fast_preset_before_the_residual_learns_to_grasp_from_demonstrations_within_100_episodes(tmp_path):
    from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
    from prosthetic_grasp.experiments.rollout import run_episodes
    from prosthetic_grasp.experiments.training.trained_policy import TrainedPolicy

    out = tmp_path / "fast"
    assert main(["train", "--no-progress", "--preset", "fast@3", "--seed", "1", "--out", str(out)]) == 0
    trainer = Trainer(make_config("fast@3", seed=1), out)
    assert trainer.resume() and trainer.agent_episodes == 100 and not trainer.config.residual
    learned = run_episodes(ProstheticGraspEnv(), TrainedPolicy.from_file(out / "best_policy.pt"), 30, seed=4242,
                           progress=False)  # fmt: skip
    assert learned.success_rate >= 0.8


@pytest.mark.slow
def test_the_fast_preset_keeps_grasping_on_the_authors_hand_with_no_flag_but_the_hand(tmp_path):
    """fast@3 never grasped on the authors' hand (0 of 100 on 3 seeds); fast@5, a residual on the expert that hand
    declares, must hold it through its 100 episodes: its final policy, not only the kept one."""
    from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
    from prosthetic_grasp.env.options import EnvOptions
    from prosthetic_grasp.experiments.rollout import run_episodes
    from prosthetic_grasp.experiments.training.trained_policy import TrainedPolicy

    out = tmp_path / "authors"
    assert main(["train", "--no-progress", "--preset", "fast", "--hand", "authors", "--seed", "2", "--out",
                 str(out)]) == 0  # fmt: skip
    env = ProstheticGraspEnv(EnvOptions(hand="authors"))
    final = run_episodes(env, TrainedPolicy.from_file(out / "policy.pt"), 30, seed=4242, progress=False)
    assert final.success_rate >= 0.9
