"""Observation encoders shared by the policies: an MLP, a spatial-softmax conv image encoder, and the
perception encoder that embeds a robot state plus any number of cameras into one feature vector.

The image encoder follows Lynch et al. 2019 / Levine et al. 2016: a small conv stack whose feature maps
are reduced to keypoints (expected x, y of each channel's spatial softmax), which keeps "where things are"
and is independent of the image size.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch
from torch import Tensor, nn

MIN_IMAGE_SIZE = 16


class MLP(nn.Sequential):
    """Linear layers with `activation` (and optionally LayerNorm before it) between them; no output activation."""

    def __init__(
        self,
        input_dim: int,
        hidden_dims: Sequence[int],
        output_dim: int,
        activation: type[nn.Module] = nn.ReLU,
        layer_norm: bool = False,
    ) -> None:
        dims = [input_dim, *hidden_dims, output_dim]
        if any(d < 1 for d in dims):
            raise ValueError(
                f"MLP dims must all be >= 1, got input {input_dim}, hidden {list(hidden_dims)}, output {output_dim}"
            )
        layers: list[nn.Module] = []
        for d_in, d_out in zip(dims[:-2], dims[1:-1], strict=True):
            layers.append(nn.Linear(d_in, d_out))
            if layer_norm:
                layers.append(nn.LayerNorm(d_out))
            layers.append(activation())
        layers.append(nn.Linear(dims[-2], dims[-1]))
        super().__init__(*layers)
        self.input_dim = input_dim
        self.output_dim = output_dim


class SpatialSoftmax(nn.Module):
    """(B, C, H, W) feature maps -> (B, 2K) keypoints [x_0, y_0, x_1, y_1, ...] in [-1, 1].

    Each keypoint is the expected image position under the softmax of one channel (x along W, y along H,
    -1 at the first pixel, +1 at the last). With `num_keypoints`, a 1x1 conv first maps the C channels to
    K; otherwise K = C. The softmax temperature is learned (as its log, so it stays positive) unless
    `learnable_temperature` is False.
    """

    def __init__(
        self,
        in_channels: int,
        num_keypoints: int | None = None,
        temperature: float = 1.0,
        learnable_temperature: bool = True,
    ) -> None:
        super().__init__()
        if in_channels < 1:
            raise ValueError(f"in_channels must be >= 1, got {in_channels}")
        if num_keypoints is not None and num_keypoints < 1:
            raise ValueError(f"num_keypoints must be >= 1 or None, got {num_keypoints}")
        if not temperature > 0:
            raise ValueError(f"temperature must be > 0, got {temperature}")
        self.in_channels = in_channels
        self.num_keypoints = num_keypoints or in_channels
        self.keypoint_proj = nn.Conv2d(in_channels, num_keypoints, kernel_size=1) if num_keypoints else None
        log_t = torch.tensor(float(temperature)).log()
        if learnable_temperature:
            self.log_temperature = nn.Parameter(log_t)
        else:
            self.register_buffer("log_temperature", log_t)

    @property
    def output_dim(self) -> int:
        return 2 * self.num_keypoints

    def forward(self, features: Tensor) -> Tensor:
        if features.dim() != 4 or features.shape[1] != self.in_channels:
            raise ValueError(
                f"expected feature maps of shape (B, {self.in_channels}, H, W), got {tuple(features.shape)}"
            )
        if self.keypoint_proj is not None:
            features = self.keypoint_proj(features)
        b, k, h, w = features.shape
        attention = torch.softmax(features.reshape(b, k, h * w) / self.log_temperature.exp(), dim=-1)
        attention = attention.reshape(b, k, h, w)
        xs = torch.linspace(-1.0, 1.0, w, device=features.device, dtype=attention.dtype)
        ys = torch.linspace(-1.0, 1.0, h, device=features.device, dtype=attention.dtype)
        x = (attention.sum(dim=2) * xs).sum(dim=-1)  # marginal over rows, then expectation along W
        y = (attention.sum(dim=3) * ys).sum(dim=-1)  # marginal over columns, then expectation along H
        return torch.stack([x, y], dim=-1).reshape(b, 2 * k)


class ImageEncoder(nn.Module):
    """Float images (B, C, H, W) in [0, 1] -> (B, out_dim): stride-2 3x3 convs + ReLU, spatial softmax, linear.

    `image_size` is the nominal input size, checked at construction; any H, W >= 16 works because the
    spatial softmax does not depend on the feature map size.
    """

    def __init__(
        self,
        in_channels: int = 3,
        image_size: int = 128,
        channels: Sequence[int] = (32, 64, 128),
        out_dim: int = 64,
    ) -> None:
        super().__init__()
        if in_channels < 1 or out_dim < 1 or not channels or any(c < 1 for c in channels):
            raise ValueError(
                f"in_channels, out_dim and every entry of channels must be >= 1 (and channels non-empty), got "
                f"in_channels={in_channels}, channels={list(channels)}, out_dim={out_dim}"
            )
        if image_size < MIN_IMAGE_SIZE:
            raise ValueError(f"image_size must be >= {MIN_IMAGE_SIZE}, got {image_size}")
        self.in_channels = in_channels
        self.image_size = image_size
        self.out_dim = out_dim
        layers: list[nn.Module] = []
        for c_in, c_out in zip([in_channels, *channels[:-1]], channels, strict=True):
            layers += [nn.Conv2d(c_in, c_out, kernel_size=3, stride=2, padding=1), nn.ReLU()]
        self.convs = nn.Sequential(*layers)
        self.spatial_softmax = SpatialSoftmax(channels[-1])
        self.proj = nn.Linear(self.spatial_softmax.output_dim, out_dim)

    @property
    def output_dim(self) -> int:
        return self.out_dim

    def forward(self, images: Tensor) -> Tensor:
        if images.dim() != 4 or images.shape[1] != self.in_channels:
            raise ValueError(f"expected images of shape (B, {self.in_channels}, H, W), got {tuple(images.shape)}")
        if min(images.shape[-2:]) < MIN_IMAGE_SIZE:
            raise ValueError(f"images must be at least {MIN_IMAGE_SIZE}x{MIN_IMAGE_SIZE}, got {tuple(images.shape)}")
        if not images.is_floating_point():
            raise ValueError(f"images must be float in [0, 1], got dtype {images.dtype}")
        return self.proj(self.spatial_softmax(self.convs(images)))


def _module_key(image_key: str) -> str:
    """nn.ModuleDict forbids '.', which LeRobot keys such as 'observation.images.front' contain."""
    return image_key.replace(".", "__")


class PerceptionEncoder(nn.Module):
    """Embed a state vector and each camera with its own encoder, concatenated as [state, *image_keys].

    Inputs may carry any leading dims, e.g. (B, T): state (..., state_dim) and images[key] (..., C, H, W);
    they are flattened for the encoders and the output (..., output_dim) gets them back. `state_out=0` passes
    the state through as it comes (already normalised by the preprocessor): the plain reference MLP's inputs.
    """

    def __init__(
        self,
        state_dim: int,
        image_keys: Sequence[str],
        image_size: int,
        state_hidden: Sequence[int] = (256, 256),
        state_out: int = 64,
        image_out: int = 64,
        image_channels: int = 3,
    ) -> None:
        super().__init__()
        if state_dim < 1:
            raise ValueError(f"state_dim must be >= 1, got {state_dim}")
        self.image_keys = list(image_keys)
        if len(set(self.image_keys)) != len(self.image_keys):
            raise ValueError(f"image_keys must be distinct, got {self.image_keys}")
        module_keys = [_module_key(k) for k in self.image_keys]
        if len(set(module_keys)) != len(module_keys):
            raise ValueError(f"image_keys collide once '.' is replaced by '__': {self.image_keys}")
        self.state_dim = state_dim
        if state_out < 0:
            raise ValueError(f"state_out must be >= 0 (0: the state itself), got {state_out}")
        self.state_encoder = MLP(state_dim, state_hidden, state_out) if state_out else nn.Identity()
        state_out = state_out or state_dim
        self.image_encoders = nn.ModuleDict(
            {
                mk: ImageEncoder(in_channels=image_channels, image_size=image_size, out_dim=image_out)
                for mk in module_keys
            }
        )
        self._output_dim = state_out + len(self.image_keys) * image_out

    @property
    def output_dim(self) -> int:
        return self._output_dim

    def forward(self, state: Tensor, images: Mapping[str, Tensor] | None = None) -> Tensor:
        images = images or {}
        if state.dim() < 1 or state.shape[-1] != self.state_dim:
            raise ValueError(f"expected state of shape (..., {self.state_dim}), got {tuple(state.shape)}")
        if set(images) != set(self.image_keys):
            raise ValueError(f"expected images for keys {sorted(self.image_keys)}, got {sorted(images)}")
        lead = state.shape[:-1]
        parts = [self.state_encoder(state.reshape(-1, self.state_dim))]
        for key in self.image_keys:
            img = images[key]
            if img.dim() != len(lead) + 3 or img.shape[: len(lead)] != lead:
                raise ValueError(
                    f"images[{key!r}] has shape {tuple(img.shape)}; expected (*{tuple(lead)}, C, H, W) "
                    f"matching the state's leading dims"
                )
            parts.append(self.image_encoders[_module_key(key)](img.reshape(-1, *img.shape[-3:])))
        return torch.cat(parts, dim=-1).reshape(*lead, self._output_dim)
