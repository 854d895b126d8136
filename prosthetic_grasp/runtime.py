"""Run an exported grasp policy on a controller: one measurement vector in, one finger command out.

Imports NumPy and ONNX Runtime (or, with `backend="numpy"`, NumPy and the `onnx` reader) only, never
PyTorch. Make the file with
`prosthetic-grasp export RUN_DIR --format onnx --out policy.onnx`; it holds the observation normalization
and the action clipping, so the controller feeds raw measurements (the environment's observation vector
of the run's observation set) and gets commands in [-1, 1].

    from prosthetic_grasp.runtime import GraspController
    controller = GraspController("policy.onnx")
    command = controller(measurement)        # float64 measurement (n_obs,) -> float32 command (n_act,)

A policy trained with `residual` corrects its scripted expert: the controller computes the expert's command
(eq. 5) from the same measurement and adds the policy's correction. The expert reads the distance to the object
relative to its value at the start of the reach, so call `controller.reset()` when a reach begins (the next
measurement sets that reference, as the simulator's reset does). A policy trained with `obs_history` > 1 sees
past frames too: feed it one frame of its observation set per control step (20 ms), and the controller keeps
the history (`reset()` empties it; the first frame of a reach fills it, as the simulator's reset does). Other
policies keep no state.

A palm-camera student (`prosthetic-grasp distill`, observation set O6) takes the sensed vector and the
camera's raw uint8 image: `controller(sensed, image=image)` (or `controller({"image": ..., "sensed": ...})`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

INPUT_NAME: str = "measurement"
IMAGE_INPUT: str = "image"  # a student's uint8 (batch, height, width, channels)
SENSED_INPUT: str = "sensed"  # a student's float64 (batch, n_sensed)
OUTPUT_NAME: str = "command"
METADATA_KEY: str = "prosthetic_grasp"  # JSON: n_obs, n_act, obs_set, obs_extra, hand, action_mode, source run


BACKENDS: tuple[str, ...] = ("onnxruntime", "numpy")


class GraspController:
    """A policy exported to ONNX, run on one CPU thread.

    Args:
        path: an .onnx file written by `prosthetic-grasp export`.
        backend: "onnxruntime" runs the graph; "numpy" reads its weights and runs the same layers in NumPy
            (no ONNX Runtime needed, fewer microseconds per call).
        threads: ONNX Runtime intra-op threads (1 is fastest for one small vector).
    """

    def __init__(self, path: str | Path, backend: str = "onnxruntime", threads: int = 1) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
        path = Path(path)
        if path.suffix != ".onnx":
            raise ValueError(
                f"{path}: GraspController runs ONNX files; export one with --format onnx "
                "(TorchScript files need PyTorch to run)"
            )
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such policy file; write it with 'prosthetic-grasp export'")
        self.backend = backend
        raw = self._load_numpy(path) if backend == "numpy" else self._load_onnxruntime(path, threads)
        if raw is None:
            raise ValueError(f"{path}: not written by 'prosthetic-grasp export' (no {METADATA_KEY} metadata)")
        self.metadata: dict = json.loads(raw)
        self.image_shape: tuple[int, ...] | None = None
        if self.metadata.get("kind") == "student":
            self.image_shape = tuple(self.metadata["image_shape"])
            self.metadata["n_obs"] = self.metadata["n_sensed"]
            self._image = np.empty((1, *self.image_shape), dtype=np.uint8)
        self.n_obs: int = int(self.metadata["n_obs"])
        self.n_act: int = int(self.metadata["n_act"])
        self.obs_set: str = self.metadata["obs_set"]
        # obs_history: the graph reads `frames` frames, obs_history_step control steps apart, newest first
        self.frames: int = int(self.metadata.get("obs_history", 1))
        self._history_step = int(self.metadata.get("obs_history_step", 1))
        self.n_frame: int = self.n_obs // self.frames
        # the last (frames - 1) * step + 1 frames, a ring: row _newest is the latest (-1: none since reset)
        self._history = np.empty(((self.frames - 1) * self._history_step + 1, self.n_frame), dtype=np.float64)
        self._newest = -1
        self._frame = np.empty(self.n_frame, dtype=np.float64)
        # A residual policy's expert (export.residual_metadata): its rule, and where its inputs lie in x.
        self.residual: dict | None = self.metadata.get("residual")
        self._reference_distance: float | None = None
        if self.residual is not None and "joints" in self.residual["closure"]:
            c = self.residual["closure"]
            self._proximal = np.array(c["joints"], dtype=np.intp)
            self._proximal_open = np.array(c["open"], dtype=np.float64)
            self._inv_proximal_span = 1.0 / (np.array(c["closed"], dtype=np.float64) - self._proximal_open)
        self._input = np.empty((1, self.n_obs), dtype=np.float64)
        self._output = np.empty((1, self.n_act), dtype=np.float32)
        if backend == "onnxruntime":  # bound once to these arrays: a call copies nothing and allocates nothing
            self._binding = self._session.io_binding()
            self._binding.bind_cpu_input(SENSED_INPUT if self.image_shape else INPUT_NAME, self._input)
            if self.image_shape:
                self._binding.bind_cpu_input(IMAGE_INPUT, self._image)
            self._binding.bind_output(OUTPUT_NAME, "cpu", 0, np.float32, list(self._output.shape),
                                      self._output.ctypes.data)  # fmt: skip

    def _load_onnxruntime(self, path: Path, threads: int) -> str | None:
        try:
            import onnxruntime as ort
        except ImportError:
            raise ImportError("GraspController needs onnxruntime: pip install 'prosthetic-grasp[deploy]'") from None
        options = ort.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        self._session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        return self._session.get_modelmeta().custom_metadata_map.get(METADATA_KEY)

    def _load_numpy(self, path: Path) -> str | None:
        try:
            import onnx
            from onnx import numpy_helper
        except ImportError:
            raise ImportError(
                "backend='numpy' reads the file with onnx: pip install 'prosthetic-grasp[deploy]'"
            ) from None
        model = onnx.load(str(path))
        raw = next((p.value for p in model.metadata_props if p.key == METADATA_KEY), None)
        if raw is None:
            return None
        meta = json.loads(raw)
        if meta.get("kind") == "student":
            raise ValueError(f"{path}: a palm-camera student runs on backend='onnxruntime' only")
        w = {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}
        self._mean, self._inv_std = w["obs_mean"].astype(np.float64), w["obs_inv_std"].astype(np.float64)
        self._clip = float(meta["obs_clip"])
        self._layers = []
        for k in range(int(meta["layers"]) + 1):
            weight, bias = w[f"trunk.{2 * k}.weight"], w[f"trunk.{2 * k}.bias"]
            self._layers.append((weight.T.astype(np.float32).copy(), bias.astype(np.float32)))
        return raw

    def _run_numpy(self, x: np.ndarray) -> np.ndarray:
        h = np.clip((x - self._mean) * self._inv_std, -self._clip, self._clip).astype(np.float32)
        *hidden, (w_out, b_out) = self._layers
        for w, b in hidden:
            h = np.maximum(h @ w + b, 0.0)
        out = h @ w_out[:, : self.n_act] + b_out[: self.n_act]
        return np.clip(np.tanh(out), -1.0, 1.0)

    def reset(self) -> None:
        """A reach begins: the next measurement's distance to the object is the reference of the normalized
        distance that a residual policy's expert reads, and a history policy's past frames are forgotten (a
        no-op for other policies)."""
        self._reference_distance = None
        self._newest = -1

    def _stack(self, frame: np.ndarray) -> None:
        """The graph's input: `frame`, then the frames obs_history_step, 2 obs_history_step, ... calls before it
        (at the start of a reach, `frame` again, as if the hand had rested there)."""
        history, span = self._history, len(self._history)
        if self._newest < 0:
            history[:] = frame
            self._newest = 0
        else:
            self._newest = (self._newest + 1) % span
            history[self._newest] = frame
        n = self.n_frame
        for i in range(self.frames):
            self._input[0, i * n : (i + 1) * n] = history[(self._newest - i * self._history_step) % span]

    def _expert_command(self, x: np.ndarray) -> np.float32:
        """The residual policy's scripted expert (eq. 5) on the measurement `x`."""
        assert self.residual is not None
        rule, where = self.residual["expert"], self.residual["distance"]
        if "r_rel" in where:
            i = where["r_rel"]
            distance = math.hypot(float(x[i]), float(x[i + 1]))
        else:
            distance = float(x[where["abs_r_rel_xy"]])
        if self._reference_distance is None:
            self._reference_distance = max(distance, 1e-9)
        if "element" in self.residual["closure"]:
            closure = float(x[self.residual["closure"]["element"]])
        else:
            closure = max(((x[self._proximal] - self._proximal_open) * self._inv_proximal_span).tolist())
        near = distance / self._reference_distance < rule["critical_distance"] or distance < rule["close_distance"]
        target = rule["h_closed"] if near else rule["h_open"]
        return np.float32(np.clip(rule["gain"] * (target - closure), -1.0, 1.0))

    def __call__(self, measurement: np.ndarray | dict[str, np.ndarray], image: np.ndarray | None = None) -> np.ndarray:
        """The command (n_act,) in [-1, 1] for one measurement (n_frame,), one frame of the observation set (a
        student: the sensed vector, and the camera `image`, or both as O6's dict); ValueError on a wrong size or
        NaN."""
        if isinstance(measurement, dict):
            measurement, image = measurement["sensed"], measurement["image"]
        if self.image_shape is not None:
            if image is None or np.shape(image) != self.image_shape:
                raise ValueError(f"a palm-camera student needs image= of shape {self.image_shape} (uint8), got "
                                 f"{None if image is None else np.shape(image)}")  # fmt: skip
            self._image[0] = image
        elif image is not None:
            raise ValueError(f"this controller runs a state policy (observation set {self.obs_set}): it takes no image")
        if np.shape(measurement) != (self.n_frame,):
            raise ValueError(
                f"measurement must be a vector of {self.n_frame} values (observation set {self.obs_set}), "
                f"got shape {np.shape(measurement)}"
            )
        x = self._input
        frame = x[0] if self.frames == 1 else self._frame
        frame[:] = measurement
        if not math.isfinite(frame.sum()):  # NaN or inf anywhere makes the sum non-finite (the history keeps none)
            bad = np.flatnonzero(~np.isfinite(frame))
            raise ValueError(f"measurement has NaN or infinite values at index {', '.join(map(str, bad[:5]))}")
        if self.frames > 1:
            self._stack(frame)
        if self.backend == "numpy":
            out = self._run_numpy(x[0])
        else:
            self._session.run_with_iobinding(self._binding)
            out = self._output[0].copy()
        if self.residual is None:
            return out
        return np.clip(self._expert_command(x[0]) + out, -1.0, 1.0).astype(np.float32)
