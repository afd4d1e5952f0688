"""A frozen encoder's embeddings of every frame of a play dataset, computed once and kept on disk.

A pixel policy trains on windows of these instead of images: its encoder is frozen, so an embedding depends only on
the frame and the weights, and encoding the hour's 108,000 frames once (about a minute on two cores at 64 px) replaces
encoding 64 windows x 33 frames every step. The cache lives beside the camera cache (`lerobot-lfp cache`'s home,
never inside the dataset root), under the encoder's weights digest, and is rebuilt when the camera cache it was made
from changes (its fingerprint is kept in a JSON sidecar).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import torch

from lerobot_lfp.data.cache_home import dataset_cache_dir
from lerobot_lfp.data.camera_cache import load_or_build_image_cache
from lerobot_lfp.vision.encoder import CameraEncoders, weights_digest

logger = logging.getLogger(__name__)

EMBEDDING_KEY_PREFIX = "observation.embeddings."
CHUNK = 1024  # frames encoded at once


def embedding_key(camera: str) -> str:
    """The batch key of a camera's cached embeddings: observation.images.static -> observation.embeddings.static."""
    return EMBEDDING_KEY_PREFIX + camera.rsplit(".", 1)[-1]


def load_or_build_embeddings(root: str | Path, meta, encoder: CameraEncoders,
                             cache_dir: str | Path | None = None) -> dict[str, np.ndarray]:
    """{embedding_key(camera): (N, D) float32} for every camera of `encoder`, over all N frames of the dataset."""
    root = Path(root)
    base = Path(cache_dir) if cache_dir is not None else dataset_cache_dir(root)
    folder = base / "embeddings" / weights_digest(encoder)
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for camera in encoder.cameras:
        if camera not in meta.features:
            raise ValueError(f"the encoder reads camera {camera!r}, which the dataset at {root} does not have; its "
                             f"cameras: {sorted(k for k, f in meta.features.items() if f.get('dtype') == 'video')}")
        frames, frames_path = load_or_build_image_cache(root, meta, camera, base)
        want = {"frames": frames_path.with_suffix(".json").read_text(), "shape": [len(frames), encoder.embedding_dim]}
        npy = folder / f"{camera}.npy"
        sidecar = npy.with_suffix(".json")
        if npy.is_file() and sidecar.is_file() and json.loads(sidecar.read_text()) == want:
            out[embedding_key(camera)] = np.load(npy)
            continue
        logger.info("encoding %d frames of %s into %s", len(frames), camera, npy)
        emb = encode_frames(encoder, camera, frames)
        tmp = npy.with_suffix(".tmp.npy")
        np.save(tmp, emb)
        tmp.replace(npy)  # a stopped run leaves no half-written cache behind
        sidecar.write_text(json.dumps(want))
        out[embedding_key(camera)] = emb
    return out


@torch.no_grad()
def encode_frames(encoder: CameraEncoders, camera: str, frames: np.ndarray) -> np.ndarray:
    """(N, H, W, 3) uint8 frames -> (N, D) float32 standardised embeddings, CHUNK frames at a time."""
    encoder.eval()
    out = np.empty((len(frames), encoder.embedding_dim), dtype=np.float32)
    for i in range(0, len(frames), CHUNK):
        out[i:i + CHUNK] = encoder.embed(camera, torch.from_numpy(np.asarray(frames[i:i + CHUNK]))).numpy()
    return out
