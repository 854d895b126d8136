"""best_policy.pt: the best test's policy, or with confirm_episodes one confirmed on more episodes and never worse
there than the final policy."""

import json
import math
from pathlib import Path
from types import SimpleNamespace

import torch

from prosthetic_grasp.cli import main
from prosthetic_grasp.experiments.training.config import TrainConfig, make_config
from prosthetic_grasp.experiments.training.records.best_policy import CONFIRM_SEED_OFFSET, BestPolicy


class FakeRun(SimpleNamespace):
    """What BestPolicy sees of a trainer: the confirmation's success is whatever the test says `policy` is; each
    policy is its own number of gradient steps."""

    @property
    def agent(self):
        return SimpleNamespace(updates=list(self.true_success).index(self.policy))

    def score(self, episodes, seed):
        self.scored.append((episodes, seed))
        return self.returns.get(self.policy, 40.0), self.true_success[self.policy]

    def save_policy(self, path):
        self.saved.append(self.policy)


def fake_run(confirm_episodes, true_success):
    return FakeRun(config=make_config(confirm_episodes=confirm_episodes, seed=3), run_dir=Path("/nowhere"),
                   best_test_success=-1.0, best_test_return=-math.inf, best_confirmed=(-1.0, -math.inf),
                   true_success=true_success, returns={}, policy=None, scored=[], saved=[])  # fmt: skip


def run_tests(run, hook, rows):
    for policy, success in rows:
        run.policy = policy
        hook.tested(run, {"test_success": success, "test_return": 40.0})


def test_a_lucky_test_replaces_the_kept_policy_without_confirmation_and_not_with_it():
    rows = [("a", 0.8), ("lucky", 1.0), ("b", 0.9)]  # the tests' successes; "lucky" is worse than it tested
    truth = {"a": 0.9, "lucky": 0.6, "b": 0.95, "final": 0.97}
    plain = fake_run(0, truth)
    run_tests(plain, BestPolicy(), rows)
    plain.policy = "final"
    BestPolicy().finished(plain)
    assert plain.saved == ["a", "lucky"] and plain.scored == []  # the paper's way: "lucky" is kept
    confirmed = fake_run(20, truth)
    run_tests(confirmed, BestPolicy(), rows)
    assert confirmed.saved == ["a"]  # "lucky" confirmed at 60 % against a's 90 %; "b" never beat the 100 % test
    confirmed.policy = "final"
    BestPolicy().finished(confirmed)
    assert confirmed.saved == ["a", "final"] and confirmed.best_confirmed == (0.97, 40.0)
    assert {s for s in confirmed.scored} == {(20, 3 + CONFIRM_SEED_OFFSET)}  # the same episodes every time


def test_the_final_policy_is_not_kept_when_it_confirms_worse():
    run = fake_run(20, {"a": 0.9, "final": 0.7})
    run_tests(run, BestPolicy(), [("a", 0.8)])
    run.policy = "final"
    BestPolicy().finished(run)
    assert run.saved == ["a"] and run.best_confirmed == (0.9, 40.0)


def test_a_run_with_confirmation_trains_resumes_and_old_configs_read_without_it(tmp_path):
    run = tmp_path / "run"
    tiny = ["--frames=600", "--learning-starts=100", "--epoch-frames=100", "--test-every-epochs=2",
            "--test-episodes=1", "--checkpoint-every-epochs=2", "--buffer-size=5000", "--hidden=32",
            "--batch-size=32", "--no-progress"]  # fmt: skip
    assert main(["train", *tiny, "--frames=400", "--confirm-episodes=2", "--out", str(run)]) == 0
    assert (run / "best_policy.pt").exists()
    state = torch.load(sorted((run / "checkpoints").glob("*.pt"))[-1], weights_only=False)
    assert len(state["counters"]["best_confirmed"]) == 2
    assert main(["train", "--resume", str(run), "--frames=600", "--no-progress"]) == 0
    saved = json.loads((run / "config.json").read_text())
    assert saved["confirm_episodes"] == 2
    del saved["confirm_episodes"]  # a config.json written before the option: the behaviour of then
    assert TrainConfig.from_dict(saved).confirm_episodes == 0


def test_a_tie_in_confirmed_success_goes_to_the_newer_policy_whatever_its_return():
    run = fake_run(30, {"a": 1.0, "final": 1.0})
    run.returns = {"a": 42.0, "final": 41.6}  # as fast-confirm30 seed 50: 100 fresh episodes found a at 94 %
    run_tests(run, BestPolicy(), [("a", 1.0)])
    run.policy = "final"
    BestPolicy().finished(run)
    assert run.saved == ["a", "final"]


def test_a_policy_is_confirmed_once_even_when_the_final_test_follows_the_ends_confirmation():
    run = fake_run(30, {"a": 0.9, "final": 1.0})
    hook = BestPolicy()
    run_tests(run, hook, [("a", 0.8)])
    run.policy = "final"
    hook.finished(run)  # the end's confirmation, then the final test of the same policy
    run_tests(run, hook, [("final", 1.0)])
    assert len(run.scored) == 2 and run.saved == ["a", "final", "final"]
