"""The palm camera's image for observation set O6: colour, depth or both, as uint8 (height, width, channels).

Shadows and reflections are off: from inside the palm they change little of what the camera sees and they
cost three quarters of a frame (64 x 64 RGB: about 12 ms with them, 3 ms without, software EGL).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from prosthetic_grasp.env.observations import DEPTH_RANGE, IMAGE_CHANNELS
from prosthetic_grasp.env.rendering import make_renderer, missing_backend


class PalmCamera:
    """Renders camera `camera` of `model` at `size` x `size` pixels; the renderer is made at the first image."""

    def __init__(self, model: mujoco.MjModel, camera: str, size: int, channels: str) -> None:
        if channels not in IMAGE_CHANNELS:
            raise ValueError(f"unknown image_channels {channels!r}; choose one of {', '.join(IMAGE_CHANNELS)}")
        if size <= 0:
            raise ValueError(f"image_size must be a whole number > 0, got {size}")
        self.model, self.camera, self.size, self.channels = model, camera, int(size), channels
        self.shape = (self.size, self.size, IMAGE_CHANNELS[channels])
        self._renderer: mujoco.Renderer | None = None

    def capture(self, data: mujoco.MjData, noise: float | None = None, rng: np.random.Generator | None = None
                ) -> np.ndarray:  # fmt: skip
        """The image now; with `noise`, Gaussian noise of that standard deviation (fraction of 255) drawn from `rng`."""
        if self._renderer is None:
            self._renderer = make_renderer(self.model, self.size, self.size)
        r = self._renderer
        parts = []
        if self.channels in ("rgb", "rgbd"):
            r.disable_depth_rendering()
            parts.append(self._render(data).astype(np.float32))
        if self.channels in ("depth", "rgbd"):
            r.enable_depth_rendering()
            depth = self._render(data)
            parts.append((np.minimum(depth, DEPTH_RANGE) * (255.0 / DEPTH_RANGE))[..., None])
        image = parts[0] if len(parts) == 1 else np.concatenate(parts, axis=-1)
        if noise:
            assert rng is not None
            image = image + rng.normal(0.0, 255.0 * noise, image.shape).astype(np.float32)
        return np.clip(np.rint(image), 0, 255).astype(np.uint8)

    def _render(self, data: mujoco.MjData) -> np.ndarray:
        r = self._renderer
        assert r is not None
        r.update_scene(data, camera=self.camera)
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        return r.render()

    def close(self) -> None:
        """Release the renderer (a later image makes a new one)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # an OpenGL context cannot be pickled
        state["model"] = None  # the environment gives its own after unpickling
        return state


def palm_camera_for(model: mujoco.MjModel, hand_name: str, camera: str, obs_set: str, size: int,
                    channels: str) -> PalmCamera:  # fmt: skip
    """The palm camera an image observation set (`obs_set`) renders: ValueError naming what is missing where the
    machine has no rendering backend or the hand (`hand_name`) no camera (`camera`: its name, empty for none)."""
    problem = missing_backend()
    if problem:
        raise ValueError(f"obs_set={obs_set} renders the palm camera: {problem}")
    if not camera:
        raise ValueError(f"obs_set={obs_set} needs a palm camera; hand {hand_name!r} has none")
    return PalmCamera(model, camera, size, channels)
