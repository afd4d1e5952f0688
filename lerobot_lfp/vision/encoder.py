"""The frozen camera encoder of the pixel recipe: one small conv net per camera, trained once on the play frames
(`lerobot_lfp.vision.train_encoder`), then frozen, its embeddings cached for training (`embedding_cache`) and computed
live at run time by the policy.

Why frozen and small: on two CPU cores a policy that encodes every frame of every window end-to-end costs seconds a
step; a representation learned once and cached (PVR, R3M) makes the policy's training as cheap as the state recipe's.
The head is flatten + linear, not a spatial softmax: the desk's lamps change colour, not position, and keypoints
drop colour. Embeddings are standardised with the play frames' mean and std (kept in the module), so the policy's
state normaliser sees features of unit scale.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from torch import Tensor, nn

ENCODER_FILE = "encoder.safetensors"
ENCODER_CONFIG = "encoder_config.json"


@dataclass
class EncoderSpec:
    """What rebuilds the encoder: its cameras (LeRobot keys), input size and widths."""

    cameras: list[str]
    image_size: int = 64
    channels: list[int] = field(default_factory=lambda: [32, 32, 32])
    embedding_dim: int = 64

    def __post_init__(self) -> None:
        if not self.cameras:
            raise ValueError("an encoder needs at least one camera")
        if self.image_size < 16 or self.image_size % 8:
            raise ValueError(f"image_size must be a multiple of 8 and >= 16, got {self.image_size}")
        if len(self.channels) < 3 or any(c < 1 for c in self.channels) or self.embedding_dim < 1:
            raise ValueError(f"channels needs >= 3 positive widths and embedding_dim >= 1, got {self.channels}, "
                             f"{self.embedding_dim}")


class FrameEncoder(nn.Module):
    """(B, 3, H, W) float in [0, 1] -> (B, D): three stride-2 3x3 convs (any more at stride 1), flatten, linear,
    LayerNorm (DrQ's encoder shape; at 64 px the last maps are 8x8)."""

    def __init__(self, image_size: int, channels: Sequence[int], embedding_dim: int) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        c_in = 3
        for i, c_out in enumerate(channels):
            layers += [nn.Conv2d(c_in, c_out, 3, stride=2 if i < 3 else 1, padding=1), nn.ReLU()]
            c_in = c_out
        self.convs = nn.Sequential(*layers).to(memory_format=torch.channels_last)
        self.image_size = image_size
        side = image_size // 8
        self.fc = nn.Sequential(nn.Linear(c_in * side * side, embedding_dim), nn.LayerNorm(embedding_dim))

    def forward(self, images: Tensor) -> Tensor:
        # channels-last: oneDNN's faster layout for small convs on CPU (about 1.5x here)
        return self.fc(self.convs(images.contiguous(memory_format=torch.channels_last)).flatten(1))


def as_float_images(images: Tensor, image_size: int, key: str) -> Tensor:
    """uint8 (..., H, W, 3) or float (..., 3, H, W) in [0, 1] -> float (N, 3, H, W), with the size checked."""
    if images.dtype == torch.uint8:
        images = images.movedim(-1, -3).float() / 255.0
    if images.dim() < 4 or images.shape[-3] != 3 or tuple(images.shape[-2:]) != (image_size, image_size):
        raise ValueError(f"camera {key!r}: expected images of shape (..., 3, {image_size}, {image_size}) (or uint8 "
                         f"(..., {image_size}, {image_size}, 3)), got {tuple(images.shape)}")
    return images.reshape(-1, *images.shape[-3:])


class CameraEncoders(nn.Module):
    """One FrameEncoder per camera and the embeddings' standardisation; `forward` gives (..., D) per camera."""

    def __init__(self, spec: EncoderSpec) -> None:
        super().__init__()
        self.spec = spec
        self.nets = nn.ModuleDict({_module_key(k): FrameEncoder(spec.image_size, spec.channels, spec.embedding_dim)
                                   for k in spec.cameras})
        d = spec.embedding_dim
        self.register_buffer("mean", torch.zeros(len(spec.cameras), d))
        self.register_buffer("std", torch.ones(len(spec.cameras), d))

    @property
    def cameras(self) -> list[str]:
        return list(self.spec.cameras)

    @property
    def embedding_dim(self) -> int:
        return self.spec.embedding_dim

    def raw(self, key: str, images: Tensor) -> Tensor:
        """Unstandardised (N, D) embeddings of one camera's (N, 3, H, W) float images (the training objectives')."""
        return self.nets[_module_key(key)](images)

    def embed(self, key: str, images: Tensor) -> Tensor:
        """Standardised embeddings of one camera, images uint8 (..., H, W, 3) or float (..., 3, H, W)."""
        if key not in self.spec.cameras:
            raise ValueError(f"camera {key!r} has no encoder; this encoder was trained on {self.spec.cameras}")
        lead = images.shape[:-3]
        x = as_float_images(images, self.spec.image_size, key)
        i = self.spec.cameras.index(key)
        z = (self.raw(key, x) - self.mean[i]) / self.std[i]
        return z.reshape(*lead, self.spec.embedding_dim)

    def forward(self, images: Mapping[str, Tensor]) -> dict[str, Tensor]:
        return {k: self.embed(k, images[k]) for k in self.spec.cameras}


def _module_key(key: str) -> str:
    return key.replace(".", "__")  # nn.ModuleDict forbids '.'


def weights_digest(encoder: CameraEncoders) -> str:
    """sha256 over the encoder's tensors (names, shapes, bytes): what an embedding cache is keyed to."""
    h = hashlib.sha256()
    for name, t in sorted(encoder.state_dict().items()):
        h.update(name.encode())
        h.update(str(tuple(t.shape)).encode())
        h.update(t.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:32]


def save_encoder(encoder: CameraEncoders, folder: str | Path, extra: dict | None = None) -> Path:
    from safetensors.torch import save_file

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    save_file({k: v.contiguous() for k, v in encoder.state_dict().items()}, str(folder / ENCODER_FILE))
    meta = {"spec": asdict(encoder.spec), "digest": weights_digest(encoder), **(extra or {})}
    (folder / ENCODER_CONFIG).write_text(json.dumps(meta, indent=2))
    return folder


def read_encoder_meta(folder: str | Path) -> dict:
    """An encoder folder's JSON ({"spec": ..., "digest": ...}), its spec checked; an error naming what is missing."""
    folder = Path(folder)
    cfg_path, weights = folder / ENCODER_CONFIG, folder / ENCODER_FILE
    if not cfg_path.is_file() or not weights.is_file():
        raise FileNotFoundError(f"{folder} is not an encoder folder: expected {ENCODER_CONFIG} and {ENCODER_FILE} "
                                f"(written by python -m lerobot_lfp.vision.train_encoder)")
    meta = json.loads(cfg_path.read_text())
    if not isinstance(meta, dict) or not isinstance(meta.get("spec"), dict) or not isinstance(meta.get("digest"), str):
        raise ValueError(f"{cfg_path} holds no encoder spec and digest: {str(meta)[:200]}")
    EncoderSpec(**meta["spec"])  # checks its values
    return meta


def load_encoder(folder: str | Path) -> CameraEncoders:
    """An encoder saved by `save_encoder`, frozen (eval mode, no gradients); its digest checked against its file."""
    from safetensors.torch import load_file

    folder = Path(folder)
    meta = read_encoder_meta(folder)
    weights = folder / ENCODER_FILE
    encoder = CameraEncoders(EncoderSpec(**meta["spec"]))
    encoder.load_state_dict(load_file(str(weights)))
    digest = weights_digest(encoder)
    if meta.get("digest") != digest:
        raise ValueError(f"{weights}: weights digest {digest} differs from the {meta.get('digest')} its "
                         f"{ENCODER_CONFIG} names (a file replaced or corrupt)")
    return freeze(encoder)


def freeze(encoder: CameraEncoders) -> CameraEncoders:
    encoder.eval()
    for p in encoder.parameters():
        p.requires_grad_(False)
    return encoder


def make_vision_encoder(config) -> CameraEncoders:
    """A pixel policy's frozen encoder: loaded from `config.vision_encoder_path` when that folder exists (its digest
    must be the config's), else built from the config's vision_* fields for a checkpoint's weights to fill."""
    path = config.vision_encoder_path
    if path is not None and Path(path).is_dir():
        encoder = load_encoder(path)
        digest = weights_digest(encoder)
        if config.vision_encoder_digest is not None and digest != config.vision_encoder_digest:
            raise ValueError(f"the encoder at {path} has weights digest {digest}, the policy's config names "
                             f"{config.vision_encoder_digest}: it was replaced since the policy was configured")
        return encoder
    spec = EncoderSpec(cameras=list(config.vision_cameras), image_size=config.vision_image_size,
                       channels=list(config.vision_channels), embedding_dim=config.vision_embedding_dim)
    return freeze(CameraEncoders(spec))
