"""Export a trained policy as one standalone file: ONNX (for `prosthetic_grasp.runtime`) or TorchScript.

The exported graph maps a raw measurement to the test-time command: normalize with the run's running
mean and standard deviation, clip at the run's bound, take the policy's mean, squash by tanh, clip to
[-1, 1]. It accepts one measurement (n_obs,) or a batch (batch, n_obs) in float64; normalization runs in
float64 and the network in float32, exactly as `TrainedPolicy` does.

A policy trained with `residual` exports its correction network the same way, with its scripted expert's
parameters and where the expert's inputs lie in the measurement (`residual_metadata`) in the file's metadata:
the runtime adds the expert's command to the correction, as `TrainedPolicy` does (ONNX only).

A palm-camera student (`distill`) exports with two inputs, the raw uint8 image (batch, height, width,
channels) and the sensed vector (batch, n_sensed) in float64; its image scaling and normalization are inside.
"""

from __future__ import annotations

import importlib.util
import io
import json
import warnings
from pathlib import Path

import torch
from torch import nn

from prosthetic_grasp.experiments.atomic_files import atomic_path, atomic_write_bytes
from prosthetic_grasp.experiments.training.trained_policy import (
    DistilledPolicy,
    RunPolicy,
    TrainedPolicy,
    residual_metadata,
)
from prosthetic_grasp.runtime import IMAGE_INPUT, INPUT_NAME, METADATA_KEY, OUTPUT_NAME, SENSED_INPUT

FORMATS: dict[str, str] = {"onnx": ".onnx", "torchscript": ".pt"}
"""Export format -> file suffix."""


class DeployablePolicy(nn.Module):
    """Normalization, the policy trunk's mean and the squash, as one module with no Python-side state."""

    def __init__(self, policy: TrainedPolicy) -> None:
        super().__init__()
        self.trunk = policy.policy.trunk
        self.n_act = policy.n_act
        self.obs_clip = float(min(policy.obs_clip, 1e30))  # no normalization: a bound nothing reaches
        self.register_buffer("obs_mean", torch.as_tensor(policy.obs_mean, dtype=torch.float64))
        self.register_buffer("obs_inv_std", torch.as_tensor(policy.obs_inv_std, dtype=torch.float64))

    def forward(self, measurement: torch.Tensor) -> torch.Tensor:
        # (buffers are Tensors; the stubs type a module's attributes as Tensor | Module, and TorchScript
        # cannot read a class-level annotation under postponed evaluation)
        z = torch.clamp((measurement - self.obs_mean) * self.obs_inv_std, -self.obs_clip, self.obs_clip)  # type: ignore[operator]
        mean = self.trunk(z.float())[..., : self.n_act]
        return torch.clamp(torch.tanh(mean), -1.0, 1.0)


def missing_requirement(fmt: str) -> str | None:
    """What must be installed for `fmt`, or None when it can be written."""
    if fmt not in FORMATS:
        return f"unknown export format {fmt!r}; choose one of {', '.join(FORMATS)}"
    if fmt == "onnx" and importlib.util.find_spec("onnx") is None:
        return "ONNX export needs the onnx package: pip install 'prosthetic-grasp[deploy]'"
    return None


def export_policy(policy: RunPolicy, fmt: str, out: str | Path, source: str = "") -> Path:
    """Write `policy` to `out` in `fmt` (atomically); returns the path. ValueError, before anything is
    written, for an unknown format, a missing package or a file name that does not suit the format."""
    problem = missing_requirement(fmt)
    if problem:
        raise ValueError(problem)
    if not str(out).endswith(FORMATS[fmt]):
        raise ValueError(f"--out {str(out)!r} must end in {FORMATS[fmt]} for --format {fmt}")
    residual = residual_metadata(policy) if isinstance(policy, TrainedPolicy) and policy.residual else None
    if residual is not None and fmt != "onnx":
        raise ValueError("a residual policy exports to ONNX only (the runtime adds its expert's command): "
                         "use --format onnx")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(policy, DistilledPolicy):
        return _export_student(policy, fmt, out, source)
    module = DeployablePolicy(policy).eval()
    cfg = policy.config
    env = policy.env_options
    metadata = {"n_obs": policy.n_obs, "n_act": policy.n_act, "obs_set": env.obs_set, "obs_extra": env.obs_extra,
                "hand": env.hand, "obs_clip": module.obs_clip, "layers": cfg["layers"], "action_mode": env.action_mode,
                "source": source, "seed": cfg.get("seed")}  # fmt: skip
    if residual is not None:
        metadata["residual"] = residual
    if env.obs_history > 1:  # the controller keeps the history: it is fed one frame at a time
        metadata["obs_history"], metadata["obs_history_step"] = env.obs_history, env.obs_history_step
    return _write(module, {INPUT_NAME: torch.zeros(1, policy.n_obs, dtype=torch.float64)}, metadata, fmt, out,
                  script=True)


def _export_student(policy: DistilledPolicy, fmt: str, out: Path, source: str) -> Path:
    """A palm-camera student: inputs image (uint8) and sensed (float64), output the command."""
    module = policy.student.eval()
    env = policy.env_options
    metadata = {"kind": "student", "image_shape": list(policy.image_shape), "n_sensed": module.n_sensed,
                "n_act": policy.n_act, "obs_set": env.obs_set, "image_channels": env.image_channels,
                "action_mode": env.action_mode, "source": source, "seed": policy.config.get("seed")}  # fmt: skip
    inputs = {IMAGE_INPUT: torch.zeros(1, *policy.image_shape, dtype=torch.uint8),
              SENSED_INPUT: torch.zeros(1, module.n_sensed, dtype=torch.float64)}
    return _write(module, inputs, metadata, fmt, out, script=False)


def _write(module: nn.Module, inputs: dict[str, torch.Tensor], metadata: dict, fmt: str, out: Path,
           script: bool) -> Path:  # fmt: skip
    """`module` as ONNX (inputs named as in `inputs`, any batch size) or TorchScript (scripted, or traced on
    `inputs` when `script` is False), with `metadata` inside, written atomically."""
    example = tuple(inputs.values())
    if fmt == "onnx":
        import onnx

        buffer = io.BytesIO()
        axes = {name: {0: "batch"} for name in (*inputs, OUTPUT_NAME)}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the TorchScript-based exporter's deprecation notice
            torch.onnx.export(  # a BytesIO (the stubs say a path) keeps the file write atomic
                module, example, buffer,  # type: ignore[arg-type]
                input_names=list(inputs), output_names=[OUTPUT_NAME], dynamic_axes=axes, dynamo=False,
            )  # fmt: skip
        model = onnx.load_from_string(buffer.getvalue())
        entry = model.metadata_props.add()
        entry.key, entry.value = METADATA_KEY, json.dumps(metadata)
        onnx.checker.check_model(model)
        atomic_write_bytes(out, model.SerializeToString())
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # TorchScript is deprecated in PyTorch 2.10+
            saved = torch.jit.script(module) if script else torch.jit.trace(module, example)
        with atomic_path(out) as tmp:
            saved.save(str(tmp), _extra_files={"prosthetic_grasp.json": json.dumps(metadata)})
    return out
