"""The fast update and the options beyond the paper: hand-derived gradients equal autograd's, the Q-filter,
bfloat16, expert-state starts, and the refusals of options that cannot work together."""

import itertools

import numpy as np
import pytest
import torch
from conftest import make_batch

from prosthetic_grasp.agent.fused_sac import FusedSAC
from prosthetic_grasp.agent.sac import SACSettings
from prosthetic_grasp.cli import main
from prosthetic_grasp.experiments.training import config as config_module
from prosthetic_grasp.experiments.training.config import make_config
from prosthetic_grasp.experiments.training.trainer import Trainer


def _batch(n=16, n_obs=3, seed=0, n_expert=6):
    return make_batch(n, n_obs, seed, terminated=np.arange(n) % 5 == 0, n_expert=n_expert)


def _autograd_gradients(agent, batch):
    losses = agent.losses(batch)
    total = losses["loss_v"] + losses["loss_q"] + losses["loss_pi"] + losses.get("loss_bc", 0.0)
    return torch.autograd.grad(total, agent.params, allow_unused=True), losses


@pytest.mark.parametrize("twin_q,layer_norm,bc,learn_alpha", list(itertools.product([False, True], repeat=4)))
def test_hand_derived_gradients_equal_autograd(twin_q, layer_norm, bc, learn_alpha):
    settings = SACSettings(hidden=16, layers=2, reward_scale=5.0, twin_q=twin_q, critic_layer_norm=layer_norm,
                           bc_weight=2.0 if bc else 0.0, learn_alpha=learn_alpha)  # fmt: skip
    agent = FusedSAC(3, 1, settings, seed=3)
    for i in range(3):  # away from the initialization
        agent.update(_batch(seed=i))
    batch = _batch(seed=10)
    state = agent.generator.get_state()
    grads, losses, alpha_grad = agent._gradients(batch)
    agent.generator.set_state(state)  # the same action noise
    reference, ref_losses = _autograd_gradients(agent, batch)
    for g, r in zip(grads, reference):
        torch.testing.assert_close(g, r, rtol=1e-4, atol=1e-6)
    for key in ref_losses:
        assert float(losses[key]) == pytest.approx(float(ref_losses[key].detach()), rel=1e-5, abs=1e-7), key
    if learn_alpha:
        ref_alpha = torch.autograd.grad(ref_losses["loss_alpha"], agent.log_alpha)[0]
        torch.testing.assert_close(alpha_grad, ref_alpha)
    assert ("loss_bc" in losses) == bc


def test_q_filter_clones_only_expert_samples_that_q_prefers():
    agent = FusedSAC(3, 1, SACSettings(hidden=16, layers=2, bc_weight=1.0), seed=0)
    for i in range(5):
        agent.update(_batch(seed=i))
    no_expert = _batch(seed=20, n_expert=0)
    assert float(agent._gradients(no_expert)[1]["loss_bc"]) == 0.0
    batch = _batch(seed=20, n_expert=16)
    q_demo = torch.tensor([0.0, 2.0, 0.0, 2.0])
    q_policy = torch.tensor([1.0, 1.0, 1.0, 1.0])
    keep, n_expert = agent._bc_mask(batch._replace(expert=np.array([True, True, False, True])), q_demo, q_policy)
    assert keep.tolist() == [False, True, False, True] and n_expert == 3.0
    # The loss is the mean squared error of the kept samples' mean action over the expert count.
    grads, losses, _ = agent._gradients(batch)
    assert float(losses["loss_bc"]) >= 0.0


@pytest.mark.skipif(not config_module.bf16_supported(), reason="this CPU has no native bfloat16")
def test_bf16_gradients_stay_close_to_float32():
    kwargs = dict(hidden=64, layers=2, reward_scale=5.0, twin_q=True)
    torch.manual_seed(0)  # the networks' initialization draws from the global generator
    exact = FusedSAC(8, 1, SACSettings(**kwargs), seed=1)
    torch.manual_seed(0)
    low = FusedSAC(8, 1, SACSettings(bf16=True, **kwargs), seed=1)
    batch = _batch(n=64, n_obs=8, seed=3)
    g32, l32, _ = exact._gradients(batch)
    g16, l16, _ = low._gradients(batch)
    for a, b in zip(g32, g16):
        assert float((a - b).norm() / (a.norm() + 1e-12)) < 0.05
    assert float(l16["loss_q"]) == pytest.approx(float(l32["loss_q"]), rel=0.02)


SMALL = dict(
    frames=500, learning_starts=100, epoch_frames=100, test_every_epochs=2, test_episodes=1,
    checkpoint_every_epochs=2, buffer_size=5000, hidden=32, batch_size=32,
)  # fmt: skip
FAST = dict(twin_q=True, learn_alpha=True, critic_layer_norm=True, bc_weight=1.0, expert_starts=1.0)


def test_expert_starts_hand_over_before_the_grasp_and_fill_the_expert_buffer(tmp_path):
    t = Trainer(make_config(seed=2, **SMALL, expert_starts=1.0), tmp_path / "run")
    lead = t.agent_stream.expert_lead
    assert t.expert.critical_distance <= lead <= 1.0
    t._collect(t.agent_stream, t.rollout_buffer, expert=False)
    # The expert led (into D') until the hand came within the drawn distance; then the agent took one step.
    led = t.expert_buffer.size
    assert led >= 1 and t.rollout_buffer.size == 1 and t.agent_stream.env._steps == led + 1
    np.testing.assert_array_equal(t.rollout_buffer.obs[0], t.expert_buffer.next_obs[led - 1])
    assert t.agent_stream.expert_lead == 0.0
    # Without the option no episode is led.
    plain = Trainer(make_config(seed=2, **SMALL), tmp_path / "plain")
    plain._collect(plain.agent_stream, plain.rollout_buffer, expert=False)
    assert plain.expert_buffer.size == 0 and plain.rollout_buffer.size == 1


def test_fast_options_resume_bit_for_bit(tmp_path, monkeypatch):
    full = Trainer(make_config(seed=1, **SMALL, **FAST), tmp_path / "full")
    full.run(progress=False)
    first = Trainer(make_config(seed=1, **SMALL, **FAST), tmp_path / "split")
    collect = first._collect

    def interrupted(*args, **kwargs):
        if first.frames == 250:
            raise KeyboardInterrupt
        collect(*args, **kwargs)

    monkeypatch.setattr(first, "_collect", interrupted)
    with pytest.raises(KeyboardInterrupt):
        first.run(progress=False)
    second = Trainer(make_config(seed=1, **SMALL, **FAST), tmp_path / "split")
    assert second.resume() and second.frames == 200
    second.run(progress=False)
    for a, b in zip(full.agent.params, second.agent.params):
        assert torch.equal(a, b)
    assert full.expert_buffer.size == second.expert_buffer.size


@pytest.mark.parametrize(
    "flags,needle",
    [
        (["--bc-weight", "1", "--beta", "0"], "bc_weight=1.0 clones the expert samples"),
        (["--critic-layer-norm", "--fused-update", "false"], "critic_layer_norm needs fused_update=true"),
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
    t = Trainer(make_config(seed=0, **SMALL), tmp_path / "run")
    t.run_dir.mkdir(parents=True)
    t._writer = t._tensorboard()
    results = iter([(30.0, 1.0), (20.0, 1.0), (42.0, 1.0), (43.0, 0.9)])  # (return, success) of four tests
    monkeypatch.setattr(t, "test", lambda: next(results))
    kept = []
    monkeypatch.setattr(t, "save_policy", lambda path: kept.append(t.best_test_return))
    for epoch in range(4):
        t._record_test(epoch)
    t._writer.close()
    assert kept == [30.0, 42.0]  # the first test, then the tie with a higher return; never a lower success


@pytest.mark.slow
def test_fast_preset_learns_to_grasp_within_100_episodes(tmp_path):
    from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
    from prosthetic_grasp.experiments.rollout import run_episodes
    from prosthetic_grasp.experiments.training.trained_policy import TrainedPolicy

    out = tmp_path / "fast"
    assert main(["train", "--no-progress", "--preset", "fast", "--seed", "1", "--out", str(out)]) == 0
    trainer = Trainer(make_config("fast", seed=1), out)
    assert trainer.resume() and trainer.agent_stream.episodes == 100
    learned = run_episodes(ProstheticGraspEnv(), TrainedPolicy.from_file(out / "best_policy.pt"), 30, seed=4242,
                           progress=False)  # fmt: skip
    assert learned.success_rate >= 0.8
