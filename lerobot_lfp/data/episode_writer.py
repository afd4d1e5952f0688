"""Durable writer of LeRobotDataset v3.0 datasets for data collection.

Why this module exists: LeRobot 0.4.4 keeps a ``pyarrow.ParquetWriter`` open on the shared data file
and on the shared ``meta/episodes`` file until ``finalize()``, rewrites ``info.json`` / ``stats.json``
in place, and concatenates every new episode into one shared mp4 per camera.  A collection killed
before ``finalize()`` therefore leaves footer-less parquet files and metadata that points at data
that is not there.  ``EpisodeWriter`` keeps LeRobot's own writing code
(``LeRobotDataset.create`` / ``add_frame`` / ``save_episode`` / ``finalize``) but makes every episode
a transaction:

1. **Staging.**  The wrapped ``LeRobotDataset`` writes into ``<root>/.lfp_staging/`` (same layout as a
   dataset root), never into ``<root>`` itself.  Temp PNGs, temp mp4s, the open parquet writers and
   the in-place rewrites of ``info.json`` / ``stats.json`` / ``tasks.parquet`` all happen there, where
   the LeRobot loader never looks.
2. **One set of files per episode.**  After ``save_episode()`` the writer calls ``finalize()`` (footers
   written) and resets LeRobot's "latest episode" bookkeeping, so the next episode takes the path
   LeRobot itself takes when recording is resumed: *new* data / episodes-metadata / video files with the
   next file index.  No committed file is ever reopened, appended to, or concatenated into.
3. **Publish.**  The finished files are checked (row count, video duration) and moved into ``<root>``
   with ``os.replace`` (atomic on one filesystem): ``tasks.parquet``, videos, data, episodes metadata,
   ``stats.json`` and, last, ``info.json``.  ``info.json`` (``total_episodes``) is the commit point.
   At every instant ``<root>`` is a dataset that ``LeRobotDataset(repo_id, root=root)`` loads with every
   committed episode; during the few renames of a publish, files of the not-yet-committed episode can be
   present but are invisible (info.json does not count them).
4. **Repair on resume** (``dataset_repair``).  ``EpisodeWriter(..., resume=True)`` first deletes staging
   leftovers, LeRobot temp dirs (``images/``, ``tmpXXXXXXXX/``) and every data / video / episodes-metadata
   file or row that belongs to no committed episode; if it had to discard such files it also recomputes ``stats.json``
   from the per-episode stats and drops tasks added by the discarded episode.  Then it reopens the
   dataset for appending (``LeRobotDataset(repo_id, root=root)`` in 0.4.4, ``LeRobotDataset.resume`` in 0.6).

LeRobot internals used: the dataset's and its metadata's ``root`` (redirected to the staging dir), their "latest
episode" (reset after each episode), ``meta.episodes`` (the committed rows, which LeRobot reads to pick the next
file indices), the unflushed metadata buffer (cleared when an episode is discarded) and the ``meta/episodes`` row
layout. Each reach goes through ``lerobot_compat``, which knows where 0.4.4 and 0.6 keep them (0.6 moved the write
state into a ``DatasetWriter`` that finalizes once: a fresh one is made per episode).  Nothing in LeRobot is patched.

A 0-episode dataset created by this writer is removed again by ``close()``.
"""

from __future__ import annotations

import contextlib
import copy
import json
import logging
import os
import shutil
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, Self

if TYPE_CHECKING:
    from types import TracebackType

    import numpy as np
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_lfp.data.dataset_files import (
    EPISODES_DIR,
    INFO_PATH,
    STATS_PATH,
    TASKS_PATH,
    durable_replace,
    fsync_dir,
    read_info,
)
from lerobot_lfp.data.dataset_repair import repair_dataset
from lerobot_lfp.errors import UserError
from lerobot_lfp.lerobot_compat import (
    committed_episode_rows,
    drop_unsaved_episode_metadata,
    latest_saved_episode,
    open_dataset_for_append,
    stop_image_writer,
    write_next_episode_to,
)

logger = logging.getLogger(__name__)

STAGING_DIRNAME = ".lfp_staging"
"""Scratch root of the wrapped LeRobotDataset, inside the dataset root (same filesystem: atomic renames)."""

_LOCK_NAME = ".writer.lock"
_INIT_DIRNAME = "init"
_VISUAL = ("image", "video")


class DatasetBusyError(UserError, RuntimeError):
    """Another writer holds the dataset root's lock."""


class NotADatasetError(UserError, FileExistsError):
    """`resume=True` on a folder that is not a dataset this writer can continue; nothing in it was touched."""


class EpisodeWriter:
    """Append episodes to a LeRobotDataset v3.0 so that every returned ``write_episode`` survives a kill."""

    def __init__(
        self,
        root: str | Path,
        repo_id: str,
        fps: int,
        features: dict,
        *,
        use_videos: bool = True,
        resume: bool = False,
        video_backend: str = "pyav",
    ) -> None:
        """Create a new dataset at root, or (resume=True) reopen an existing one to append.

        root exists and resume=False -> FileExistsError naming the root and saying to pass --resume or
        choose another root (an existing *empty* directory counts as missing).  resume=True and root
        missing -> create new.  resume=True on an existing dataset whose features/fps differ ->
        ValueError naming the difference.  With use_videos=False, "video" features are stored as
        "image" (PNG in parquet) because LeRobot refuses video features without videos.
        """
        self.root = Path(root)
        self.repo_id = repo_id
        self.fps = int(fps)
        self.use_videos = use_videos
        self.video_backend = video_backend
        if use_videos:  # the AV1 encoder prints its banner (4 lines) for every video it opens; errors only
            os.environ.setdefault("SVT_LOG", "1")
        self._features = _normalise_features(features, use_videos)
        self._staging = self.root / STAGING_DIRNAME
        self._ds: LeRobotDataset | None = None
        self._rows: list[dict[str, Any]] = []
        self._num_episodes = 0
        self._num_frames = 0
        self._closed = False
        self._created = False  # this writer published the initial (0-episode) info.json
        self._dirty = False  # a publish may have been interrupted: repair before trusting root
        self._made_root = False  # the root directory itself was created by this writer
        self._lock_fd: int | None = None

        if self.root.exists() and not self.root.is_dir():
            raise FileExistsError(f"Dataset root {self.root} exists and is not a directory.")
        vacant = _is_vacant(self.root)
        if not vacant and not resume:
            raise FileExistsError(
                f"Dataset root {self.root} already exists. Pass --resume (resume=True) to append "
                "episodes to it, or choose another root."
            )
        try:
            if vacant:
                self._create_new()
            else:
                self._open_existing()
        except BaseException:
            self._abandon()
            raise

    # ------------------------------------------------------------------ public API

    @property
    def num_episodes(self) -> int:
        """Committed episodes on disk (after resume: those found plus those written since)."""
        return self._num_episodes

    @property
    def num_frames(self) -> int:
        """Committed frames on disk."""
        return self._num_frames

    def write_episode(self, frames: Mapping[str, np.ndarray], task: str | list[str]) -> None:
        """Write one episode and commit it to disk before returning.

        frames: feature key -> array with leading time dim T (e.g. 'observation.state' (T, D) float32,
        'action' (T, 8), 'observation.images.static' (T, H, W, 3) uint8).  Numeric features are cast
        to the declared dtype.  task: one string for the whole episode or one per frame.  Uses
        add_frame per frame + save_episode + finalize in the staging dir, then publishes the files
        atomically (see module doc).  On any error the episode is discarded and the dataset on disk
        is left as it was; the writer stays usable.
        """
        if self._closed:
            raise RuntimeError("EpisodeWriter is closed.")
        length, arrays = self._prepare_frames(frames)
        tasks = _prepare_tasks(task, length)
        ds = self._ensure_dataset()
        try:
            with _quiet_datasets_progress():
                for t in range(length):
                    frame: dict[str, Any] = {key: arr[t] for key, arr in arrays.items()}
                    frame["task"] = tasks[t]
                    ds.add_frame(frame)
                ds.save_episode()
                ds.finalize()  # writes the parquet footers of this episode's (staged) files
            row = self._verify_staged(ds, length)
            self._publish()
            # Same state as a freshly resumed LeRobotDataset: the next episode goes into new files.
            self._rows.append({k: v for k, v in row.items() if not k.startswith("stats/")})
            write_next_episode_to(ds, self._staging, self._rows)
            self._num_episodes += 1
            self._num_frames += length
        except BaseException:
            # Also after a successful publish (e.g. Ctrl-C just then): the next call reopens from disk.
            self._discard_partial()
            raise

    def close(self) -> None:
        """Release the dataset; idempotent.  Every written episode is already durable."""
        if self._closed:
            return
        self._closed = True
        try:
            ds, self._ds = self._ds, None
            if ds is not None:
                ds.finalize()
                stop_image_writer(ds)
            if self._dirty:
                try:
                    info = read_info(self.root)
                    if info is not None:
                        repair_dataset(self.root, info)
                except Exception:  # the next resume repairs again; do not mask the original error
                    logger.exception("Could not repair %s on close; resume will retry.", self.root)
            if self._created:
                self._remove_empty_dataset()
        finally:
            self._drop_staging()

    def _abandon(self) -> None:
        """Undo what a failed __init__ did (never touches a root another writer has locked)."""
        if self._lock_fd is None:
            return
        with contextlib.suppress(Exception):
            self._discard_partial()
            if self._created:
                self._remove_empty_dataset()
        self._drop_staging()

    def _drop_staging(self) -> None:
        shutil.rmtree(self._staging, ignore_errors=True)
        self._release_lock()
        if self._made_root:
            with contextlib.suppress(OSError):
                self.root.rmdir()  # only succeeds if nothing is left in it

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"EpisodeWriter({str(self.root)!r}, episodes={self._num_episodes}, frames={self._num_frames})"

    # ------------------------------------------------------------------ opening

    def _create_new(self) -> None:
        """Create the dataset in staging and publish its 0-episode info.json atomically."""
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        if not self.root.exists():
            self.root.mkdir(parents=True)
            self._made_root = True
        self._acquire_lock()
        self._clean_staging()
        init_root = self._staging / _INIT_DIRNAME
        ds = LeRobotDataset.create(
            self.repo_id,
            self.fps,
            copy.deepcopy(self._features),  # LeRobot stores (and later mutates) the inner dicts
            root=init_root,
            use_videos=self.use_videos,
            video_backend=self.video_backend,
        )
        (self.root / "meta").mkdir(parents=True, exist_ok=True)
        durable_replace(init_root / INFO_PATH, self.root / INFO_PATH)
        shutil.rmtree(init_root, ignore_errors=True)
        self._created = True
        self._attach(ds, [])

    def _open_existing(self) -> None:
        """Check compatibility, repair leftovers of an interrupted run, reopen with LeRobot's loader."""
        info = read_info(self.root)
        if info is None:
            if _has_payload(self.root):
                raise NotADatasetError(
                    f"{self.root} holds dataset files but meta/info.json is missing or unreadable; "
                    "it cannot be resumed."
                )
            found = _files_not_ours(self.root)
            if found:  # a folder the user made: nothing in it is deleted or rewritten
                shown = ", ".join(found[:5]) + (f" and {len(found) - 5} more" if len(found) > 5 else "")
                raise NotADatasetError(
                    f"{self.root} exists but is not a LeRobot dataset (no meta/info.json; it holds {shown}); "
                    "--resume continues a dataset, choose another root."
                )
            self._acquire_lock()
            self._repair_empty()
            self._create_new()
            return
        self._check_compatible(info)
        self._acquire_lock()
        self._clean_staging()
        repair_dataset(self.root, info)
        self._dirty = False
        if int(info["total_episodes"]) == 0:  # nothing committed yet: start the dataset afresh
            self._repair_empty()
            self._create_new()
            return
        self._reopen()

    def _reopen(self) -> None:
        try:
            ds = open_dataset_for_append(self.repo_id, self.root, self.video_backend)
        except Exception as err:
            raise RuntimeError(
                f"Could not load the dataset at {self.root} after repair ({type(err).__name__}: {err}). "
                "Set HF_HUB_OFFLINE=1 to avoid Hub look-ups for local datasets."
            ) from err
        rows = committed_episode_rows(ds)
        self._num_episodes = ds.meta.total_episodes
        self._num_frames = ds.meta.total_frames
        self._attach(ds, rows)

    def _attach(self, ds: LeRobotDataset, rows: list[dict[str, Any]]) -> None:
        """Redirect all of LeRobot's writes into the staging dir."""
        self._staging.mkdir(parents=True, exist_ok=True)
        write_next_episode_to(ds, self._staging, rows)
        self._rows = rows
        self._ds = ds

    def _ensure_dataset(self) -> LeRobotDataset:
        if self._ds is None:  # the previous episode failed: start again from what is on disk
            self._open_existing()
        assert self._ds is not None
        return self._ds

    def _check_compatible(self, info: dict) -> None:
        from lerobot_lfp.lerobot_compat import default_features

        diffs = []
        if int(info.get("fps", -1)) != self.fps:
            diffs.append(f"fps: dataset has {info.get('fps')}, requested {self.fps}")
        stored = {k: v for k, v in info.get("features", {}).items() if k not in default_features()}
        missing = sorted(set(stored) - set(self._features))
        extra = sorted(set(self._features) - set(stored))
        if missing:
            diffs.append(f"features only in the dataset: {missing}")
        if extra:
            diffs.append(f"features not in the dataset: {extra}")
        for key in sorted(set(stored) & set(self._features)):
            for field in ("dtype", "shape", "names"):
                have, want = _jsonable(stored[key].get(field)), _jsonable(self._features[key].get(field))
                if have != want:
                    diffs.append(f"{key}.{field}: dataset has {have}, requested {want}")
        if diffs:
            raise ValueError(f"Cannot resume dataset at {self.root}: " + "; ".join(diffs))

    # ------------------------------------------------------------------ one episode

    def _prepare_frames(self, frames: Mapping[str, np.ndarray]) -> tuple[int, dict[str, np.ndarray]]:
        import numpy as np

        missing = sorted(set(self._features) - set(frames))
        extra = sorted(set(frames) - set(self._features))
        if missing or extra:
            raise ValueError(f"frames keys do not match the features: missing {missing}, unexpected {extra}")
        length: int | None = None
        arrays: dict[str, np.ndarray] = {}
        for key, ft in self._features.items():
            arr = np.asarray(frames[key])
            shape = tuple(ft["shape"])
            if ft["dtype"] in _VISUAL:
                if arr.ndim != 4:
                    raise ValueError(f"{key}: expected (T, H, W, C) images, got shape {arr.shape}")
            elif ft["dtype"] != "string":
                if shape == (1,) and arr.ndim == 1:
                    arr = arr[:, None]
                if arr.ndim == 0 or arr.shape[1:] != shape:
                    raise ValueError(f"{key}: expected shape (T, {', '.join(map(str, shape))}), got {arr.shape}")
                if arr.dtype != np.dtype(ft["dtype"]):
                    arr = arr.astype(ft["dtype"])
            if length is None:
                length = int(arr.shape[0])
            elif arr.shape[0] != length:
                raise ValueError(f"{key} has {arr.shape[0]} frames, other features have {length}")
            arrays[key] = arr
        if not length:
            raise ValueError("An episode needs at least one frame.")
        return length, arrays

    def _verify_staged(self, ds: LeRobotDataset, length: int) -> dict[str, Any]:
        """Check the staged files before they become visible (LeRobot only logs some failures)."""
        import pyarrow.parquet as pq

        ep = latest_saved_episode(ds)
        if int(ep["episode_index"]) != self._num_episodes or int(ep["length"]) != length:
            raise RuntimeError(f"LeRobot saved episode {ep['episode_index']} with {ep['length']} frames")
        data = self._staging / ds.meta.data_path.format(
            chunk_index=ep["data/chunk_index"], file_index=ep["data/file_index"]
        )
        if pq.read_metadata(data).num_rows != length:
            raise RuntimeError(f"{data} does not hold {length} rows")
        for key in ds.meta.video_keys:
            duration = ep[f"videos/{key}/to_timestamp"] - ep[f"videos/{key}/from_timestamp"]
            if abs(duration - length / self.fps) > 1.5 / self.fps:
                raise RuntimeError(f"video {key} lasts {duration:.3f}s, expected {length / self.fps:.3f}s")
        return ep

    def _publish(self) -> None:
        """Move the staged episode into root; info.json last (commit point)."""
        self._dirty = True
        staged = self._staging
        if (staged / TASKS_PATH).exists():  # only rewritten when the episode brought a new task
            durable_replace(staged / TASKS_PATH, self.root / TASKS_PATH)
        for sub in ("videos", "data", EPISODES_DIR):
            for src in sorted(p for p in (staged / sub).rglob("*") if p.is_file()):
                dst = self.root / src.relative_to(staged)
                if dst.exists():
                    raise RuntimeError(f"Refusing to overwrite committed file {dst}")
                dst.parent.mkdir(parents=True, exist_ok=True)
                durable_replace(src, dst)
        durable_replace(staged / STATS_PATH, self.root / STATS_PATH)
        durable_replace(staged / INFO_PATH, self.root / INFO_PATH)
        fsync_dir(self.root / "meta")
        self._dirty = False

    def _discard_partial(self) -> None:
        """Drop the in-memory dataset and staged files of a failed episode (committed files stay)."""
        ds, self._ds = self._ds, None
        if ds is not None:
            with contextlib.suppress(Exception):
                drop_unsaved_episode_metadata(ds)  # else __del__ would flush it into staging again
            with contextlib.suppress(Exception):
                ds.finalize()
            with contextlib.suppress(Exception):
                stop_image_writer(ds)
        self._clean_staging()
        if self._dirty:  # interrupted mid-publish: remove the stray files now if we can
            with contextlib.suppress(Exception):
                info = read_info(self.root)
                if info is not None:
                    repair_dataset(self.root, info)
                    self._dirty = False

    # ------------------------------------------------------------------ repair

    def _repair_empty(self) -> None:
        """Clear an unreadable 0-episode dataset (info.json torn while being created)."""
        self._clean_staging()
        shutil.rmtree(self.root / "images", ignore_errors=True)
        for name in (INFO_PATH, STATS_PATH, TASKS_PATH):
            with contextlib.suppress(FileNotFoundError):
                (self.root / name).unlink()

    def _remove_empty_dataset(self) -> None:
        """Undo the creation of a dataset that never got an episode (only the files we made)."""
        info = read_info(self.root)
        if info is None or int(info["total_episodes"]) != 0:  # disk is the truth, not our counters
            return
        for name in (INFO_PATH, STATS_PATH, TASKS_PATH):
            with contextlib.suppress(FileNotFoundError):
                (self.root / name).unlink()
        for sub in (EPISODES_DIR, "meta", "data", "videos", "images"):
            path = self.root / sub
            if path.is_dir() and not any(p.is_file() for p in path.rglob("*")):
                shutil.rmtree(path, ignore_errors=True)

    # ------------------------------------------------------------------ staging dir and lock

    def _clean_staging(self) -> None:
        """Empty the staging dir but keep the lock file."""
        if not self._staging.is_dir():
            return
        for child in self._staging.iterdir():
            if child.name == _LOCK_NAME:
                continue
            if child.is_dir() and not child.is_symlink():
                shutil.rmtree(child, ignore_errors=True)
            else:
                child.unlink(missing_ok=True)

    def _acquire_lock(self) -> None:
        """One writer per root: a second EpisodeWriter on the same root would corrupt it."""
        if self._lock_fd is not None:
            return
        self._staging.mkdir(parents=True, exist_ok=True)
        fd = os.open(self._staging / _LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            import fcntl
        except ImportError:  # not POSIX: no locking
            self._lock_fd = fd
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise DatasetBusyError(
                f"Another process is writing to the dataset at {self.root} (it holds {self._staging / _LOCK_NAME}); "
                "wait for it to finish or choose another root."
            ) from None
        self._lock_fd = fd

    def _release_lock(self) -> None:
        if self._lock_fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._lock_fd)  # closing releases the flock
            self._lock_fd = None


# ---------------------------------------------------------------------- helpers


def _normalise_features(features: dict, use_videos: bool) -> dict[str, dict]:
    """Deep-copy the caller's features (LeRobot mutates them) and map video->image without videos."""
    from lerobot_lfp.lerobot_compat import default_features


    out = {}
    for key, ft in features.items():
        if key in default_features():
            raise ValueError(f"{key!r} is added by LeRobot itself; remove it from features")
        ft = copy.deepcopy(dict(ft))
        ft.pop("info", None)
        ft["shape"] = tuple(ft["shape"])
        if ft["dtype"] == "video" and not use_videos:
            ft["dtype"] = "image"
        out[key] = ft
    return out


def _prepare_tasks(task: str | list[str], length: int) -> list[str]:
    tasks = [task] * length if isinstance(task, str) else list(task)
    if len(tasks) != length or not all(isinstance(t, str) for t in tasks):
        raise ValueError(f"task must be a string or a list of {length} strings (one per frame)")
    return tasks


def _jsonable(value: Any) -> Any:
    """Tuples vs lists must not count as a difference between info.json and requested features."""
    return json.loads(json.dumps(value))


def _is_vacant(root: Path) -> bool:
    return not root.exists() or (root.is_dir() and not any(root.iterdir()))


def _files_not_ours(root: Path) -> list[str]:
    """Files under `root` that a writer killed while creating the dataset cannot have left: all but the staging dir
    (with its lock) and empty folders, as paths relative to `root`."""
    return sorted(str(p.relative_to(root)) for p in root.rglob("*")
                  if not p.is_dir() and STAGING_DIRNAME not in p.relative_to(root).parts)


def _has_payload(root: Path) -> bool:
    return any(any((root / sub).rglob("*.parquet")) for sub in ("data", EPISODES_DIR)) or any(
        (root / "videos").rglob("*.mp4")
    )


@contextlib.contextmanager
def _quiet_datasets_progress() -> Iterator[None]:
    """save_episode runs a per-row datasets.map with a progress bar; hide it, restore the setting."""
    from datasets.utils import logging as ds_logging

    was_enabled = ds_logging.is_progress_bar_enabled()
    ds_logging.disable_progress_bar()
    try:
        yield
    finally:
        if was_enabled:
            ds_logging.enable_progress_bar()
