"""Each camera of a dataset decoded once with PyAV into a (N, H, W, 3) uint8 .npy memory map, kept while the videos
it came from are unchanged (their sizes and mtimes, the frame count and the shape: the sidecar .json), and
rebuilt otherwise. Where the maps live is `lerobot_lfp.data.cache_home`'s business."""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

logger = logging.getLogger(__name__)

IMAGE_PREFIX = "observation.images."
CACHE_VERSION = 1


def resolve_image_keys(image_keys: Sequence[str] | None, features: dict) -> list[str]:
    if image_keys is None:
        return []
    if isinstance(image_keys, str):
        image_keys = [image_keys]
    available = [k for k, ft in features.items() if ft.get("dtype") in ("video", "image")]
    out = []
    for key in image_keys:
        full = key if key in features else IMAGE_PREFIX + key
        if full not in available:
            raise ValueError(f"image key {key!r} is not a camera of this dataset; available: {available}")
        if features[full]["dtype"] != "video":
            raise ValueError(
                f"camera {full!r} is stored as dtype {features[full]['dtype']!r}; only 'video' cameras are cached"
            )
        if full not in out:
            out.append(full)
    return out


def _video_files(meta, key: str) -> list[str]:
    """Video file of camera ``key`` for each episode (relative to the root), in episode order."""
    eps = meta.episodes
    chunks, files = eps[f"videos/{key}/chunk_index"], eps[f"videos/{key}/file_index"]
    fmt = meta.video_path
    return [fmt.format(video_key=key, chunk_index=c, file_index=f) for c, f in zip(chunks, files, strict=True)]


def _video_fingerprint(root: Path, meta, key: str) -> dict:
    files = sorted(set(_video_files(meta, key)))
    out = []
    for f in files:
        st = (root / f).stat()
        out.append([f, st.st_size, st.st_mtime_ns])
    return {"files": out, "total_frames": meta.total_frames, "fps": meta.fps}


def load_or_build_image_cache(root: Path, meta, key: str, cache_dir: Path) -> tuple[np.ndarray, Path]:
    """The (N, H, W, 3) uint8 memmap of camera ``key``, decoded once and reused while still valid."""
    h, w, c = meta.features[key]["shape"]
    shape = (meta.total_frames, int(h), int(w), int(c))
    npy, side = cache_dir / f"{key}.npy", cache_dir / f"{key}.json"
    want = {"version": CACHE_VERSION, "key": key, "shape": list(shape), **_video_fingerprint(root, meta, key)}
    if npy.is_file() and side.is_file():
        try:
            have = json.loads(side.read_text())
            arr = np.load(npy, mmap_mode="r")
            if have == want and arr.shape == shape and arr.dtype == np.uint8:
                return arr, npy
            logger.info("image cache %s is stale (source or shape changed): rebuilding", npy)
        except (OSError, ValueError) as e:  # truncated / corrupt: rebuild
            logger.info("image cache %s unreadable (%s): rebuilding", npy, e)
    cache_dir.mkdir(parents=True, exist_ok=True)
    side.unlink(missing_ok=True)  # the sidecar is written last: no sidecar = incomplete
    tmp = cache_dir / f"{key}.npy.tmp{os.getpid()}"
    try:
        arr = np.lib.format.open_memmap(tmp, mode="w+", dtype=np.uint8, shape=shape)
        _decode_camera(root, meta, key, arr)
        arr.flush()
        del arr
        os.replace(tmp, npy)
    finally:
        tmp.unlink(missing_ok=True)
    tmp_side = side.with_suffix(f".json.tmp{os.getpid()}")
    tmp_side.write_text(json.dumps(want))
    os.replace(tmp_side, side)
    return np.load(npy, mmap_mode="r"), npy


def _decode_camera(root: Path, meta, key: str, out: np.ndarray) -> None:
    """Decode every video file of camera ``key`` once, writing frame ``t`` of episode ``e`` to
    ``out[dataset_from_index[e] + t]``, matched by presentation time as LeRobot does."""
    import av

    eps = meta.episodes
    fps = meta.fps
    by_file: dict[str, list[tuple[float, int, int]]] = {}
    rows = zip(_video_files(meta, key), eps[f"videos/{key}/from_timestamp"], eps["dataset_from_index"],
               eps["length"], strict=True)
    for path, t0, first, length in rows:
        by_file.setdefault(path, []).append((float(t0), int(first), int(length)))
    filled = np.zeros(len(out), dtype=bool)
    for path, episodes in by_file.items():
        episodes.sort()
        froms = np.array([e[0] for e in episodes])
        with av.open(str(root / path)) as container:
            stream = container.streams.video[0]
            stream.thread_type = "AUTO"
            for frame in container.decode(stream):
                t = float(frame.time)
                j = int(np.searchsorted(froms, t + 0.25 / fps, side="right")) - 1
                if j < 0:
                    continue
                t0, first, length = episodes[j]
                fi = int(round((t - t0) * fps))
                if 0 <= fi < length and abs(t - t0 - fi / fps) < 0.25 / fps:
                    img = frame.to_ndarray(format="rgb24")
                    if img.shape != out.shape[1:]:
                        raise ValueError(f"{path}: frame of shape {img.shape}, features say {out.shape[1:]}")
                    out[first + fi] = img
                    filled[first + fi] = True
    if not filled.all():
        missing = np.flatnonzero(~filled)
        raise RuntimeError(
            f"camera {key!r}: {len(missing)} of {len(out)} frames not found in its videos "
            f"(first missing global index {missing[0]})"
        )
