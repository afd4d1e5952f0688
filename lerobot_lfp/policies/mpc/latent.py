"""The pixel variant's model: the desk in a latent space learned from the cameras, with the model of how an action
moves that latent.

An image encoder per camera (the play policies' conv + spatial-softmax `ImageEncoder`) maps the cameras to one
latent vector, layer-normalised so its scale cannot drift or collapse; a decoder maps the latent back to small
images, and its reconstruction error is what makes the latent describe the scene. The ensemble (`EnsembleDynamics`)
rolls the latent forward under encoded actions; it is trained to land on the encoder's latent of the frames that
followed (stop-gradient targets, as in self-predictive world models) and to decode to those frames. The robot's own
pose (normalised `observation.state` dims, the config's `proprio_names`) rides along with the latent: it is the
robot's own sensing, not the scene's, and the goal cost weighs the hand's place as the state variant does.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from lerobot_lfp.policies.common.encoders import ImageEncoder
from lerobot_lfp.policies.mpc.dynamics import EnsembleDynamics


class ImageDecoder(nn.Module):
    """(N, latent_dim) -> (N, cameras * 3, size, size) images: linear to a 4x4 map, then 2x upsampling; SiLU and a
    linear output (as Dreamer's). With ReLU and a sigmoid output it goes dead on a mostly dark scene: it draws the
    mean image whatever the latent (measured on the toy of tests/test_mpc_latent.py)."""

    def __init__(self, latent_dim: int, cameras: int, size: int, channels: int = 64) -> None:
        super().__init__()
        if size < 8 or size & (size - 1):
            raise ValueError(f"decoder_size must be a power of two >= 8, got {size}")
        self.size, self.out_channels, self.channels = size, 3 * cameras, channels
        self.fc = nn.Linear(latent_dim, channels * 16)
        ups: list[nn.Module] = []
        for _ in range(size.bit_length() - 3):  # 4 -> size
            ups += [nn.ConvTranspose2d(channels, channels, 4, stride=2, padding=1), nn.SiLU()]
        self.ups = nn.Sequential(*ups)
        self.head = nn.Conv2d(channels, self.out_channels, 3, padding=1)

    def forward(self, latent: Tensor) -> Tensor:
        x = F.silu(self.fc(latent)).view(-1, self.channels, 4, 4)
        return self.head(self.ups(x))


class LatentWorld(nn.Module):
    """The pixel variant's perception: a camera encoder per camera, merged into one layer-normed latent, and the
    decoder. The model's state is this latent joined with the proprio dims (`join`); the dynamics that roll it
    forward (`EnsembleDynamics` on latent_dim + proprio dims) are the policy's, passed to `losses`."""

    def __init__(self, image_keys: Sequence[str], image_size: int, latent_dim: int, decoder_size: int) -> None:
        super().__init__()
        if not image_keys:
            raise ValueError("the pixel model needs at least one camera (image_keys)")
        if latent_dim < 1:
            raise ValueError(f"latent_dim must be >= 1, got {latent_dim}")
        self.image_keys = list(image_keys)
        self.latent_dim = latent_dim
        self.encoders = nn.ModuleList(ImageEncoder(image_size=image_size, out_dim=latent_dim) for _ in image_keys)
        self.merge = nn.Linear(latent_dim * len(image_keys), latent_dim)
        self.norm = nn.LayerNorm(latent_dim, elementwise_affine=False)
        self.decoder = ImageDecoder(latent_dim, len(image_keys), decoder_size)

    def encode(self, images: dict[str, Tensor]) -> Tensor:
        """Each camera (..., 3, H, W) in [0, 1] -> the latent (..., latent_dim)."""
        missing = [k for k in self.image_keys if k not in images]
        if missing:
            raise ValueError(f"the pixel model reads cameras {self.image_keys}; the batch lacks {missing}")
        lead = images[self.image_keys[0]].shape[:-3]
        parts = [enc(images[k].reshape(-1, *images[k].shape[-3:])) for enc, k in zip(self.encoders, self.image_keys,
                                                                                       strict=True)]
        return self.norm(self.merge(torch.cat(parts, dim=-1))).view(*lead, self.latent_dim)

    @staticmethod
    def join(latent: Tensor, proprio: Tensor) -> Tensor:
        """The model's state: the latent and the normalised proprio dims of `observation.state`."""
        return torch.cat([latent, proprio], dim=-1)

    def targets(self, images: dict[str, Tensor]) -> Tensor:
        """What the decoder reproduces: each camera at the decoder's size, channels stacked (..., 3 * cameras, s, s)."""
        size = self.decoder.size
        out = []
        for k in self.image_keys:
            x = images[k]
            small = F.interpolate(x.reshape(-1, *x.shape[-3:]), size=(size, size), mode="area")
            out.append(small.view(*x.shape[:-3], 3, size, size))
        return torch.cat(out, dim=-3)

    def decode(self, latent: Tensor) -> Tensor:
        lead = latent.shape[:-1]
        return self.decoder(latent.reshape(-1, self.latent_dim)).view(*lead, self.decoder.out_channels,
                                                                      self.decoder.size, self.decoder.size)

    def losses(self, dynamics: EnsembleDynamics, images: dict[str, Tensor], proprio: Tensor, actions: Tensor,
               weight: Tensor) -> dict[str, Tensor]:
        """Windows: images[k] (B, T, 3, H, W), normalised proprio dims (B, T, P), encoded actions (B, H, A) with
        H <= T - 1, `weight` (latent_dim + P,) each model dim's weight in the prediction error. Returns the
        reconstruction of every frame (B,), and per window and step (B, H): the rolled-out prediction's weighted
        squared error against the encoder's (stop-gradient) latent and the proprio dims, that of predicting no
        change, and the reconstruction of the frames the predicted latents decode to."""
        h = actions.shape[1]
        latent = self.encode(images)  # (B, T, L)
        target = self.targets(images)  # (B, T, C, s, s)
        # Summed over pixels (PlaNet's, Dreamer's): a small object is then worth its pixels, not a share of the image.
        recon = (self.decode(latent) - target).pow(2).sum((-3, -2, -1)).mean(1)
        truth = self.join(latent.detach(), proprio)  # (B, T, D)
        predicted = dynamics.rollout(self.join(latent[:, 0], proprio[:, 0]), actions)  # (E, B, H, D)

        def weighted(squared: Tensor) -> Tensor:
            return (squared * weight).sum(-1) / weight.sum().clamp(min=1e-8)

        prediction = weighted((predicted - truth[None, :, 1 : h + 1]).pow(2)).mean(0)
        no_change = weighted((truth[:, 1 : h + 1] - truth[:, :1]).pow(2))
        frames = self.decode(predicted[..., : self.latent_dim].mean(0))  # the members' mean latent
        predicted_recon = (frames - target[:, 1 : h + 1]).pow(2).sum((-3, -2, -1))
        return {"reconstruction": recon, "prediction": prediction, "no_change": no_change,
                "predicted_reconstruction": predicted_recon}
