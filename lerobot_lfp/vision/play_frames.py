"""A play dataset's frames for the encoder: each camera as a decoded uint8 memmap, proprioception, actions and episode
bounds. Object state is never read here: the encoder learns from pixels, proprioception and actions only."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_lfp.data.cache_home import dataset_cache_dir
from lerobot_lfp.data.camera_cache import load_or_build_image_cache, resolve_image_keys
from lerobot_lfp.data.frames import STATE_KEY, read_frames


@dataclass
class PlayFrames:
    images: dict[str, np.ndarray]  # camera key -> (N, H, W, 3) uint8
    proprio: np.ndarray  # (N, P) float32
    action: np.ndarray  # (N, A) float32
    episode_from: np.ndarray
    episode_to: np.ndarray
    fingerprint: dict  # what the frames came from (files, sizes, mtimes): an embedding cache is keyed to it

    @property
    def num_frames(self) -> int:
        return len(self.proprio)


def proprio_index(names: list[str]) -> np.ndarray:
    """The proprioceptive parts of observation.state (`policies.common.state_names.PROPRIO_PREFIXES`)."""
    from lerobot_lfp.policies.common.state_names import proprio_state_index

    return proprio_state_index(names).numpy()


def load_play_frames(root: str | Path, cameras: list[str], repo_id: str = "local/play") -> PlayFrames:
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    root = Path(root)
    if not (root / "meta" / "info.json").is_file():
        raise FileNotFoundError(f"no LeRobot dataset at {root} (missing meta/info.json)")
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    keys = resolve_image_keys(cameras, meta.features)
    if not keys:
        raise ValueError(f"the encoder needs cameras; the dataset at {root} has "
                         f"{[k for k, f in meta.features.items() if f.get('dtype') == 'video']}")
    state, action, _ = read_frames(root, meta)
    names = list(meta.features[STATE_KEY].get("names") or [])
    proprio = np.ascontiguousarray(state[:, proprio_index(names)])
    del state
    cache = dataset_cache_dir(root)
    images, fingerprint = {}, {"root": str(root.resolve()), "total_frames": int(meta.total_frames), "cameras": {}}
    for key in keys:
        images[key], path = load_or_build_image_cache(root, meta, key, cache)
        fingerprint["cameras"][key] = path.with_suffix(".json").read_text()
    eps = meta.episodes
    return PlayFrames(images, proprio, action, np.asarray(eps["dataset_from_index"], dtype=np.int64),
                      np.asarray(eps["dataset_to_index"], dtype=np.int64), fingerprint)
