"""Export of a trained policy and the PyTorch-free runtime controller."""

import subprocess
import sys

import numpy as np
import pytest
import torch

from prosthetic_grasp.agent.networks import TanhGaussianPolicy
from prosthetic_grasp.agent.normalization import ObservationNormalizer
from prosthetic_grasp.cli import main
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.experiments.deployment.export import export_policy
from prosthetic_grasp.experiments.training.config import TrainConfig
from prosthetic_grasp.experiments.training.trained_policy import TrainedPolicy, policy_payload
from prosthetic_grasp.expert import ScriptedExpert
from prosthetic_grasp.runtime import GraspController


def _observations(n=200, obs_set="O0"):
    env = ProstheticGraspEnv(obs_set=obs_set)
    expert = ScriptedExpert()
    obs, info = env.reset(seed=3)
    out = [obs]
    while len(out) < n:
        obs, _, term, trunc, info = env.step(expert(obs, info))
        out.append(obs)
        if term or trunc:
            obs, info = env.reset(seed=len(out))
    return np.array(out)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run directory holding a policy with non-trivial weights and fitted normalization."""
    torch.manual_seed(0)
    obs = _observations()
    policy = TanhGaussianPolicy(obs.shape[1], 1, hidden=256, layers=2)
    for p in policy.parameters():
        p.data.normal_(0.0, 0.2)
    norm = ObservationNormalizer(obs.shape[1])
    norm.update(obs)
    d = tmp_path_factory.mktemp("run")
    for name in ("policy.pt", "best_policy.pt"):
        torch.save(policy_payload(policy.state_dict(), norm, TrainConfig().as_dict()), d / name)
    return d


def test_onnx_controller_matches_the_trained_policy(run_dir, tmp_path):
    policy = TrainedPolicy.from_file(run_dir / "best_policy.pt")
    path = export_policy(policy, "onnx", tmp_path / "p.onnx")
    controller = GraspController(path)
    assert (controller.n_obs, controller.n_act, controller.obs_set) == (52, 1, "O0")
    obs = _observations(300)
    ours = np.array([controller(o) for o in obs])
    reference = np.array([policy(o) for o in obs])
    assert np.abs(ours - reference).max() < 1e-5
    assert np.ptp(reference) > 0.1  # the comparison covers varied commands, not a constant
    extreme = np.full(52, 1e6)  # normalization clips inside the graph; actions stay in [-1, 1]
    assert np.abs(controller(extreme) - policy(extreme)).max() < 1e-5 and np.abs(controller(extreme)).max() <= 1
    numpy_controller = GraspController(path, backend="numpy")
    assert np.abs(np.array([numpy_controller(o) for o in obs]) - reference).max() < 1e-5
    assert np.abs(numpy_controller(extreme) - policy(extreme)).max() < 1e-5


def test_torchscript_round_trips(run_dir, tmp_path):
    policy = TrainedPolicy.from_file(run_dir / "best_policy.pt")
    path = export_policy(policy, "torchscript", tmp_path / "p.pt")
    scripted = torch.jit.load(str(path))
    obs = _observations(50)
    with torch.no_grad():
        batch = scripted(torch.as_tensor(obs)).numpy()
    assert np.abs(batch - np.array([policy(o) for o in obs])).max() < 1e-5


def test_controller_refuses_wrong_size_and_nan(run_dir, tmp_path):
    export_policy(TrainedPolicy.from_file(run_dir / "best_policy.pt"), "onnx", tmp_path / "p.onnx")
    controller = GraspController(tmp_path / "p.onnx")
    with pytest.raises(ValueError, match="must be a vector of 52 values"):
        controller(np.zeros(51))
    with pytest.raises(ValueError, match="must be a vector of 52 values"):
        controller(np.zeros((1, 52)))
    bad = np.zeros(52)
    bad[7] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite values at index 7"):
        controller(bad)
    with pytest.raises(ValueError, match="TorchScript files need PyTorch"):
        GraspController(tmp_path / "p.pt")


def test_runtime_does_not_import_torch(run_dir, tmp_path):
    export_policy(TrainedPolicy.from_file(run_dir / "best_policy.pt"), "onnx", tmp_path / "p.onnx")
    code = (
        "import sys, numpy as np; from prosthetic_grasp.runtime import GraspController; "
        f"c = GraspController({str(tmp_path / 'p.onnx')!r}); c(np.zeros(52)); "
        f"GraspController({str(tmp_path / 'p.onnx')!r}, backend='numpy')(np.zeros(52)); "
        "assert 'torch' not in sys.modules, 'torch was imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_cli_export_and_bad_input(run_dir, tmp_path, capsys):
    out = tmp_path / "policy.onnx"
    assert main(["export", str(run_dir), "--format", "onnx", "--out", str(out)]) == 0
    assert GraspController(out).n_obs == 52
    assert not list(tmp_path.glob(".*tmp"))
    for args, needle in (
        (["--format", "tflite", "--out", "x.tflite"], "unknown export format 'tflite'"),
        (["--format", "onnx", "--out", "x.pt"], "must end in .onnx"),
        (["--format", "torchscript", "--out", "x.pt", "--checkpoint", "missing.pt"], "missing.pt does not exist"),
    ):
        assert main(["export", str(run_dir), *args]) == 2
        err = capsys.readouterr().err.strip()
        assert needle in err and len(err.splitlines()) == 1
