"""Replay buffers and the beta-mixed minibatch (Algorithm 1)."""

import math

import numpy as np
import pytest

from prosthetic_grasp.agent.replay_buffer import ReplayBuffer, expert_count, sample_mixed


def _filled(capacity, n, marker):
    buf = ReplayBuffer(capacity, n_obs=3, n_act=1)
    for i in range(n):
        buf.add(np.full(3, i), np.zeros(1), marker, np.full(3, i + 1), terminated=False)
    return buf


@pytest.mark.parametrize("beta", [0.0, 0.1, 0.3, 0.5, 0.7, 0.9, 1.0])
@pytest.mark.parametrize("batch_size", [128, 7])
def test_minibatch_takes_exactly_floor_beta_m_from_the_expert_buffer(beta, batch_size):
    rollout, expert = _filled(100, 50, marker=0.0), _filled(100, 50, marker=1.0)
    batch = sample_mixed(rollout, expert, beta, batch_size, np.random.default_rng(0))
    assert batch.obs.shape == (batch_size, 3)
    assert int(batch.reward.sum()) == math.floor(beta * batch_size) == expert_count(beta, batch_size)


def test_beta_one_needs_no_rollout_data_and_beta_zero_no_expert_data():
    empty, full = ReplayBuffer(10, 3, 1), _filled(10, 5, 1.0)
    assert sample_mixed(empty, full, 1.0, 16, np.random.default_rng(0)).reward.sum() == 16
    assert sample_mixed(full, empty, 0.0, 16, np.random.default_rng(0)).reward.sum() == 16
    with pytest.raises(ValueError, match="empty"):
        sample_mixed(empty, full, 0.5, 16, np.random.default_rng(0))


def test_preallocated_ring_overwrites_the_oldest():
    buf = _filled(4, 6, marker=0.0)
    assert len(buf) == 4 and buf.obs.shape == (4, 3)
    assert sorted(buf.obs[:, 0].tolist()) == [2, 3, 4, 5]


def test_terminated_flag_is_stored_apart_from_truncation():
    buf = ReplayBuffer(4, 1, 1)
    buf.add(np.zeros(1), np.zeros(1), 0.0, np.zeros(1), terminated=True)
    buf.add(np.zeros(1), np.zeros(1), 0.0, np.zeros(1), terminated=False)  # a truncated step is not terminal
    np.testing.assert_array_equal(buf.terminated[:2], [1.0, 0.0])


def test_segments_restore_the_ring_exactly_after_it_wrapped():
    buf, segments, saved = ReplayBuffer(8, 3, 1), [], 0
    for i in range(13):  # checkpoints after 5, 10 and 13 transitions; the ring wraps after 8
        buf.add(np.full(3, i), np.full(1, -i), float(i), np.full(3, i + 1), terminated=i % 4 == 0)
        if i + 1 in (5, 10, 13):
            start = max(saved, buf.added - buf.size)  # what the trainer writes: new and still held
            segments.append((start, buf.transitions(start, buf.added)))
            saved = buf.added
    assert [(s, len(a["reward"])) for s, a in segments] == [(0, 5), (5, 5), (10, 3)]
    other = ReplayBuffer(8, 3, 1)
    other.restore(buf.added, segments)
    assert (other.size, other.position, other.added) == (buf.size, buf.position, buf.added) == (8, 5, 13)
    for name in ("obs", "action", "reward", "next_obs", "terminated"):
        np.testing.assert_array_equal(getattr(other, name), getattr(buf, name))
    with pytest.raises(ValueError, match="segments hold 3 of the 8"):
        ReplayBuffer(8, 3, 1).restore(buf.added, segments[2:])
    with pytest.raises(ValueError, match="not all held"):
        buf.transitions(0, 5)  # overwritten in the ring


def test_a_buffer_saved_whole_by_an_older_checkpoint_still_loads():
    buf = _filled(8, 5, marker=0.5)
    saved = {"capacity": 8, "size": 5, "position": 5, **{k: getattr(buf, k)[:5].copy() for k in
             ("obs", "next_obs", "action", "reward", "terminated")}}  # fmt: skip
    other = ReplayBuffer(8, 3, 1)
    other.load_state_dict(saved)
    assert (other.size, other.position, other.added) == (5, 5, 5)
    idx = np.array([0, 4, 2])
    for a, b in zip(other.gather(idx), buf.gather(idx)):
        np.testing.assert_array_equal(a, b)
