"""`prosthetic-grasp distill`: DAgger from a state teacher into a palm-camera student, resumable, a run directory."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from prosthetic_grasp.agent.networks import TanhGaussianPolicy
from prosthetic_grasp.agent.normalization import ObservationNormalizer
from prosthetic_grasp.agent.student import StudentPolicy, random_shift
from prosthetic_grasp.cli import main
from prosthetic_grasp.env.observations import obs_set_size
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.training import distill as distill_module
from prosthetic_grasp.experiments.training.config import TrainConfig
from prosthetic_grasp.experiments.training.distill import DistillConfig, Distiller, distill, student_options
from prosthetic_grasp.experiments.training.trained_policy import (
    DistilledPolicy,
    TrainedPolicy,
    load_run_policy,
    policy_payload,
)

TINY = DistillConfig(iterations=2, episodes=1, gradient_steps=4, batch_size=8, test_episodes=1, torch_threads=1)
SMALL_IMAGE = {"image_size": 32}


@pytest.fixture(scope="module")
def teacher_dir(tmp_path_factory):
    """A run directory with an O5 state policy (random weights: a teacher that commands something)."""
    torch.manual_seed(0)
    policy = TanhGaussianPolicy(obs_set_size("O5"), 1, hidden=256, layers=2)
    norm = ObservationNormalizer(obs_set_size("O5"), enabled=False)
    d = tmp_path_factory.mktemp("teacher")
    config = TrainConfig(env=EnvOptions(obs_set="O5")).as_dict()
    for name in ("policy.pt", "best_policy.pt"):
        torch.save(policy_payload(policy.state_dict(), norm, config), d / name)
    (d / "config.json").write_text(json.dumps(config))
    return d


def _distiller(teacher_dir, out, config=TINY):
    teacher = TrainedPolicy.from_file(teacher_dir / "policy.pt")
    return Distiller(teacher, teacher_dir / "policy.pt", student_options(teacher, SMALL_IMAGE), config, out)


def test_a_distillation_is_a_run_directory_that_evaluate_reads(teacher_dir, tmp_path, capsys):
    out = tmp_path / "student"
    teacher = TrainedPolicy.from_file(teacher_dir / "policy.pt")
    distiller, resumed = distill(teacher, teacher_dir / "policy.pt", student_options(teacher, SMALL_IMAGE), TINY, out,
                                 progress=False)  # fmt: skip
    assert not resumed
    for name in ("policy.pt", "best_policy.pt", "metrics.csv", "learning_curve.png", "config.json"):
        assert (out / name).is_file(), name
    rows = (out / "metrics.csv").read_text().splitlines()
    assert len(rows) == 1 + TINY.iterations
    student = load_run_policy(out)
    assert isinstance(student, DistilledPolicy)
    assert student.env_options.obs_set == "O6" and student.env_options.image_size == 32
    assert json.loads((out / "config.json").read_text())["teacher_obs_set"] == "O5"
    assert main(["evaluate", str(out), "--episodes", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["episodes"] == 1


def test_the_student_learns_the_teachers_labels(teacher_dir, tmp_path):
    """After the updates, the student's squared error on its own data is below a constant's."""
    config = DistillConfig(iterations=1, episodes=2, gradient_steps=150, batch_size=32, test_episodes=0,
                           torch_threads=1)  # fmt: skip
    d = _distiller(teacher_dir, tmp_path / "s", config)
    d.run(progress=False)
    images = torch.as_tensor(np.concatenate(d.data["image"]))
    sensed = torch.as_tensor(np.concatenate(d.data["sensed"]))
    labels = torch.as_tensor(np.concatenate(d.data["action"]))
    with torch.no_grad():
        error = torch.nn.functional.mse_loss(d.student(images, sensed), labels).item()
    assert labels.var().item() > 1e-3  # the teacher does not command a constant
    assert error < 0.5 * labels.var().item()


def test_a_killed_distillation_continues_to_the_same_student(teacher_dir, tmp_path, monkeypatch):
    whole = _distiller(teacher_dir, tmp_path / "whole")
    whole.run(progress=False)

    calls = {"n": 0}
    train = Distiller.train

    def dies_in_the_second(self):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return train(self)

    monkeypatch.setattr(Distiller, "train", dies_in_the_second)
    with pytest.raises(KeyboardInterrupt):
        _distiller(teacher_dir, tmp_path / "killed").run(progress=False)
    monkeypatch.setattr(Distiller, "train", train)
    again = _distiller(teacher_dir, tmp_path / "killed")
    assert again.resume() and again.iteration == 1
    again.run(progress=False)
    for key, value in whole.student.state_dict().items():
        torch.testing.assert_close(again.student.state_dict()[key], value, rtol=0, atol=0)
    assert again.metrics == [{**r, "wall_time_s": again.metrics[i]["wall_time_s"]} for i, r in enumerate(whole.metrics)]


def test_resuming_with_other_settings_is_refused(teacher_dir, tmp_path):
    _distiller(teacher_dir, tmp_path / "s").run(progress=False)
    other = _distiller(teacher_dir, tmp_path / "s", DistillConfig(**{**TINY.__dict__, "lr": 1e-4}))
    with pytest.raises(ValueError, match="other settings"):
        other.resume()


def test_random_shift_moves_images_by_at_most_the_pad():
    image = torch.zeros(64, 8, 8, 3, dtype=torch.uint8)
    image[:, 4, 4] = 255
    shifted = random_shift(image, torch.Generator().manual_seed(0), pad=2)
    assert shifted.dtype == torch.uint8 and shifted.shape == image.shape
    positions = {tuple(np.argwhere(s[..., 0].numpy() == 255)[0]) for s in shifted}
    assert len(positions) > 5
    assert all(2 <= r <= 6 and 2 <= c <= 6 for r, c in positions)


def test_student_preprocessing_is_inside_the_module():
    student = StudentPolicy((32, 32, 3), 4, 1)
    student.set_normalization(torch.tensor([1.0, 2.0, 3.0, 4.0]), torch.ones(4))
    out = student(torch.full((2, 32, 32, 3), 255, dtype=torch.uint8), torch.zeros(2, 4))
    assert out.shape == (2, 1) and out.abs().max() <= 1


@pytest.mark.parametrize(
    ("flags", "match"),
    [
        (["--action-mode", "fingers"], "action_mode=synergy"),
        (["--obs-set", "O2"], "observes O6"),
        (["--iterations", "0"], "iterations=0"),
        (["--image-size", "0"], "--image-size=0"),
        (["--image-size", "16"], "at least 32 px"),
    ],
)
def test_bad_distill_input_is_one_line_before_any_work(teacher_dir, tmp_path, capsys, flags, match):
    out = tmp_path / "never"
    assert main(["distill", str(teacher_dir), "--out", str(out), *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_distill_refuses_what_is_not_a_state_run(teacher_dir, tmp_path, capsys):
    assert main(["distill", str(tmp_path), "--out", str(tmp_path / "x")]) == 2
    assert "does not exist" in capsys.readouterr().err
    student = tmp_path / "student"
    _distiller(teacher_dir, student).run(progress=False)
    assert main(["distill", str(student), "--out", str(tmp_path / "y")]) == 2
    assert "camera student" in capsys.readouterr().err


def test_collection_and_test_seeds_do_not_meet():
    assert distill_module.COLLECT_SEED_OFFSET + 1000 * 1000 < distill_module.TEST_SEED_OFFSET


def test_the_exported_student_runs_on_the_controller_as_in_python(teacher_dir, tmp_path, capsys):
    pytest.importorskip("onnxruntime")
    from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
    from prosthetic_grasp.runtime import GraspController

    out = tmp_path / "student"
    _distiller(teacher_dir, out).run(progress=False)
    assert main(["export", str(out), "--format", "onnx", "--out", str(tmp_path / "s.onnx")]) == 0
    student = load_run_policy(out)
    controller = GraspController(tmp_path / "s.onnx")
    env = ProstheticGraspEnv(student.env_options)
    obs, info = env.reset(seed=11)
    for _ in range(30):
        command = controller(obs["sensed"], image=obs["image"])
        np.testing.assert_allclose(command, student(obs, info), atol=1e-5)
        np.testing.assert_array_equal(controller(obs), command)
        obs, _, _, _, info = env.step(command)
    with pytest.raises(ValueError, match="needs image= of shape"):
        controller(obs["sensed"])
    with pytest.raises(ValueError, match="onnxruntime"):
        GraspController(tmp_path / "s.onnx", backend="numpy")
    # the scorer (`benchmark FILE.onnx`) runs a student on ONNX Runtime, the one backend for its convolutions
    from prosthetic_grasp.experiments.studies.controllers import _OnnxPolicy

    scored = _OnnxPolicy(str(tmp_path / "s.onnx"))
    assert scored.controller.backend == "onnxruntime"
    obs, info = env.reset(seed=11)
    np.testing.assert_array_equal(scored(obs, info), controller(obs))
    assert main(["export", str(out), "--format", "torchscript", "--out", str(tmp_path / "s.pt")]) == 0
    scripted = torch.jit.load(str(tmp_path / "s.pt"))
    image, sensed = torch.as_tensor(obs["image"])[None], torch.as_tensor(obs["sensed"])[None]
    with torch.no_grad():
        np.testing.assert_allclose(scripted(image, sensed).numpy()[0], student(obs, info), atol=1e-6)


def test_a_distillation_in_use_is_refused(teacher_dir, tmp_path, capsys):
    from prosthetic_grasp.experiments.training.run_dir import lock_run_dir

    out = tmp_path / "busy"
    held = lock_run_dir(out, "pid 1 (distill)")
    try:
        assert main(["distill", str(teacher_dir), "--out", str(out), "--image-size", "32"]) == 2
        assert "being trained by pid 1" in capsys.readouterr().err
    finally:
        held.close()


def test_clean_shrinks_a_finished_distillation(teacher_dir, tmp_path, capsys):
    out = tmp_path / "student"
    _distiller(teacher_dir, out).run(progress=False)
    assert (out / "checkpoints").is_dir()
    assert main(["clean", str(out), "--keep", "policies", "--json"]) == 0
    assert not (out / "checkpoints").exists() and (out / "policy.pt").is_file()


def test_a_touch_teacher_reads_in_the_students_world_what_it_saw_in_its_own():
    """A teacher trained with obs_extra touch (the prosthesis world's) labels the student's episodes from the
    state and the student's own touch sensors: the vector it saw in its own world, value for value."""
    from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
    from prosthetic_grasp.expert import ScriptedExpert

    world = dict(transport="human", closing_time=0.8, user="waits", carry="compliant")
    own = ProstheticGraspEnv(obs_extra="touch", **world)
    student = ProstheticGraspEnv(obs_set="O6", image_size=16, **world)
    expert = ScriptedExpert.preset("reach")
    (obs, info), _ = own.reset(seed=4), student.reset(seed=4)
    touched = 0
    for _ in range(200):
        np.testing.assert_array_equal(student.state_observation("O0", ("touch",)), obs)
        touched += bool(obs[-6:].any())
        action = expert(obs, info)
        obs, _, terminated, truncated, info = own.step(action)
        student.step(action)
        if terminated or truncated:
            break
    assert touched > 10
    with pytest.raises(ValueError, match="for touch the hand's sensors"):
        ProstheticGraspEnv(**world).state_observation("O0", ("touch",))


def test_a_size_teacher_reads_in_the_students_world_the_size_it_saw_in_its_own():
    """A teacher trained with obs_extra object_size on the catalogue labels a palm-camera student's episodes with
    the item's exact size read from the student's world, the vector it saw in its own; the student's own
    observation holds no size."""
    from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
    from prosthetic_grasp.expert import ScriptedExpert

    own = ProstheticGraspEnv(obs_extra="object_size", objects="ycb")
    student = ProstheticGraspEnv(obs_set="O6", image_size=16, objects="ycb")
    expert = ScriptedExpert.preset("reach")
    for seed in (3, 4):
        (obs, info), (image_obs, _) = own.reset(seed=seed), student.reset(seed=seed)
        assert set(image_obs) == {"image", "sensed"}
        for _ in range(60):
            np.testing.assert_array_equal(student.state_observation("O0", ("object_size",)), obs)
            action = expert(obs, info)
            obs, _, terminated, truncated, info = own.step(action)
            student.step(action)
            if terminated or truncated:
                break
