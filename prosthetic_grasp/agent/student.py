"""A small convolutional policy on observation set O6 (palm camera image and the hand's own sensing).

The student of `prosthetic-grasp distill`: it maps the raw uint8 image (batch, height, width, channels) and
the raw sensed vector to the command in [-1, 1]. Image scaling and the sensed vector's normalization are
inside the module (buffers), so the same module runs in training, evaluation and an exported file.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch
from torch import nn

from prosthetic_grasp.agent.networks import mlp

PAD: int = 4  # (px) random-shift augmentation: pad by replicating the border, crop back at a random offset.
MIN_IMAGE_SIZE: int = 32  # (px) the smallest image the encoder's four convolutions take.


class ImageEncoder(nn.Module):
    """Four 3x3 convolutions (strides 2, 2, 2, 1) then a linear layer to `features`, LayerNorm and tanh."""

    def __init__(self, channels: int, size: int, features: int = 64, width: int = 32) -> None:
        super().__init__()
        self.convs = nn.Sequential(
            nn.Conv2d(channels, width, 3, stride=2), nn.ReLU(),
            nn.Conv2d(width, width, 3, stride=2), nn.ReLU(),
            nn.Conv2d(width, width, 3, stride=2), nn.ReLU(),
            nn.Conv2d(width, width, 3, stride=1), nn.ReLU(),
            nn.Flatten(),
        )  # fmt: skip
        with torch.no_grad():
            n_flat = self.convs(torch.zeros(1, channels, size, size)).shape[1]
        self.head = nn.Sequential(nn.Linear(n_flat, features), nn.LayerNorm(features), nn.Tanh())

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        """`image`: float (batch, channels, height, width) in [-0.5, 0.5]."""
        return self.head(self.convs(image))


STUDENT_HIDDEN: int = 256  # units per hidden layer of the student's head
STUDENT_LAYERS: int = 2  # hidden layers of the head
STUDENT_FEATURES: int = 64  # the image encoder's output size


class StudentPolicy(nn.Module):
    """tanh(MLP([encoder(image), normalized sensed])): a deterministic command from what a prosthesis senses."""

    sensed_mean: torch.Tensor
    sensed_inv_std: torch.Tensor

    def __init__(self, image_shape: tuple[int, int, int], n_sensed: int, n_act: int, hidden: int = STUDENT_HIDDEN,
                 layers: int = STUDENT_LAYERS, features: int = STUDENT_FEATURES) -> None:  # fmt: skip
        super().__init__()
        height, width, channels = image_shape
        if height != width or height < MIN_IMAGE_SIZE:
            raise ValueError(f"the student takes square images of at least {MIN_IMAGE_SIZE} px, got {height}x{width}")
        self.image_shape, self.n_sensed = image_shape, n_sensed
        self.encoder = ImageEncoder(channels, height, features)
        self.head = mlp(features + n_sensed, n_act, hidden, layers)
        self.register_buffer("sensed_mean", torch.zeros(n_sensed))
        self.register_buffer("sensed_inv_std", torch.ones(n_sensed))

    def set_normalization(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """The sensed vector's mean and standard deviation (of the first demonstrations; held fixed after)."""
        self.sensed_mean.copy_(mean)
        self.sensed_inv_std.copy_(1.0 / std.clamp_min(1e-3))

    def forward(self, image: torch.Tensor, sensed: torch.Tensor) -> torch.Tensor:
        """`image`: uint8 (batch, height, width, channels); `sensed`: (batch, n_sensed); the command (batch, n_act)."""
        x = image.permute(0, 3, 1, 2).float() / 255.0 - 0.5
        z = ((sensed.float() - self.sensed_mean) * self.sensed_inv_std).clamp(-10.0, 10.0)
        return torch.tanh(self.head(torch.cat([self.encoder(x), z], dim=-1)))

    def act(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        """The command (n_act,) for one O6 observation {"image": uint8 (H, W, C), "sensed": (n_sensed,)}."""
        with torch.no_grad():
            image = torch.as_tensor(np.asarray(obs["image"])).unsqueeze(0)
            sensed = torch.as_tensor(np.asarray(obs["sensed"])).unsqueeze(0)
            return self(image, sensed).squeeze(0).numpy()


def random_shift(image: torch.Tensor, generator: torch.Generator | None = None, pad: int = PAD) -> torch.Tensor:
    """DrQ's augmentation: each uint8 (batch, height, width, channels) image shifted by up to `pad` pixels."""
    batch, height, width, _ = image.shape
    padded = nn.functional.pad(image.permute(0, 3, 1, 2).float(), (pad,) * 4, mode="replicate")
    offsets = torch.randint(0, 2 * pad + 1, (batch, 2), generator=generator).tolist()
    crops = [padded[i, :, y : y + height, x : x + width] for i, (y, x) in enumerate(offsets)]
    return torch.stack(crops).permute(0, 2, 3, 1).to(image.dtype)
