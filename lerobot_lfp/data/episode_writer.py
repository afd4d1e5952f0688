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
4. **Repair on resume.**  ``EpisodeWriter(..., resume=True)`` first deletes staging leftovers, LeRobot
   temp dirs (``images/``, ``tmpXXXXXXXX/``) and every data / video / episodes-metadata file or row that
   belongs to no committed episode; if it had to discard such files it also recomputes ``stats.json``
   from the per-episode stats and drops tasks added by the discarded episode.  Then it reopens the
   dataset with ``LeRobotDataset(repo_id, root=root)`` and appends.

LeRobot internals used (0.4.4; all attributes LeRobot itself sets in ``create`` / ``__init__``):
``LeRobotDataset.root`` and ``LeRobotDatasetMetadata.root`` (redirected to the staging dir),
``LeRobotDataset.latest_episode`` / ``LeRobotDatasetMetadata.latest_episode`` (reset to ``None`` after
each episode), ``LeRobotDatasetMetadata.episodes`` (set to a list of committed episode rows, which is
what LeRobot reads in its resume branch), ``LeRobotDatasetMetadata.metadata_buffer`` (cleared when an
episode is discarded) and the ``meta/episodes`` row layout.  Nothing in LeRobot is patched.

A 0-episode dataset created by this writer is removed again by ``close()``.
"""

from __future__ import annotations

import contextlib
import copy
import json
import logging
import os
import re
import shutil
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, Self

if TYPE_CHECKING:
    from types import TracebackType

    import numpy as np
    import pyarrow as pa
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

logger = logging.getLogger(__name__)

STAGING_DIRNAME = ".lfp_staging"
"""Scratch root of the wrapped LeRobotDataset, inside the dataset root (same filesystem: atomic renames)."""

_LOCK_NAME = ".writer.lock"
_INIT_DIRNAME = "init"
_INFO = "meta/info.json"
_STATS = "meta/stats.json"
_TASKS = "meta/tasks.parquet"
_EPISODES_DIR = "meta/episodes"
# Directory names LeRobot's tempfile.mkdtemp(dir=root) produces while encoding videos.
_TMPDIR_RE = re.compile(r"tmp[A-Za-z0-9_]{8}")
_VISUAL = ("image", "video")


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
            ds.meta.episodes = self._rows  # 0.4.4 reads meta.episodes[-1] for the next file indices
            ds.latest_episode = None
            ds.meta.latest_episode = None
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
                ds.stop_image_writer()
            if self._dirty:
                try:
                    info = _read_info(self.root)
                    if info is not None:
                        self._repair(info)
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
        _replace(init_root / _INFO, self.root / _INFO)
        shutil.rmtree(init_root, ignore_errors=True)
        self._created = True
        self._attach(ds, [])

    def _open_existing(self) -> None:
        """Check compatibility, repair leftovers of an interrupted run, reopen with LeRobot's loader."""
        info = _read_info(self.root)
        if info is None:
            if _has_payload(self.root):
                raise RuntimeError(
                    f"{self.root} holds dataset files but meta/info.json is missing or unreadable; "
                    "it cannot be resumed."
                )
            unknown = sorted(p.name for p in self.root.iterdir() if p.name not in {STAGING_DIRNAME, "meta", "images"})
            if unknown:
                raise FileExistsError(
                    f"{self.root} exists but is not a LeRobot dataset (found {unknown}); choose another root."
                )
            self._acquire_lock()
            self._repair_empty()
            self._create_new()
            return
        self._check_compatible(info)
        self._acquire_lock()
        self._clean_staging()
        self._repair(info)
        self._dirty = False
        if int(info["total_episodes"]) == 0:  # nothing committed yet: start the dataset afresh
            self._repair_empty()
            self._create_new()
            return
        self._reopen()

    def _reopen(self) -> None:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        try:
            ds = LeRobotDataset(self.repo_id, root=self.root, video_backend=self.video_backend)
        except Exception as err:
            raise RuntimeError(
                f"Could not load the dataset at {self.root} after repair ({type(err).__name__}: {err}). "
                "Set HF_HUB_OFFLINE=1 to avoid Hub look-ups for local datasets."
            ) from err
        rows = [{k: v for k, v in row.items() if not k.startswith("stats/")} for row in ds.meta.episodes.to_list()]
        self._num_episodes = ds.meta.total_episodes
        self._num_frames = ds.meta.total_frames
        self._attach(ds, rows)

    def _attach(self, ds: LeRobotDataset, rows: list[dict[str, Any]]) -> None:
        """Redirect all of LeRobot's writes into the staging dir (0.4.4: .root and .meta.root)."""
        self._staging.mkdir(parents=True, exist_ok=True)
        ds.root = self._staging
        ds.meta.root = self._staging
        ds.meta.episodes = rows
        ds.latest_episode = None
        ds.meta.latest_episode = None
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

        ep = {k: v[0] for k, v in ds.meta.latest_episode.items()}  # 0.4.4 stores one-element lists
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
        if (staged / _TASKS).exists():  # only rewritten when the episode brought a new task
            _replace(staged / _TASKS, self.root / _TASKS)
        for sub in ("videos", "data", _EPISODES_DIR):
            for src in sorted(p for p in (staged / sub).rglob("*") if p.is_file()):
                dst = self.root / src.relative_to(staged)
                if dst.exists():
                    raise RuntimeError(f"Refusing to overwrite committed file {dst}")
                dst.parent.mkdir(parents=True, exist_ok=True)
                _replace(src, dst)
        _replace(staged / _STATS, self.root / _STATS)
        _replace(staged / _INFO, self.root / _INFO)
        _fsync_dir(self.root / "meta")
        self._dirty = False

    def _discard_partial(self) -> None:
        """Drop the in-memory dataset and staged files of a failed episode (committed files stay)."""
        ds, self._ds = self._ds, None
        if ds is not None:
            with contextlib.suppress(Exception):
                ds.meta.metadata_buffer.clear()  # else __del__ would flush it into staging again
            with contextlib.suppress(Exception):
                ds.finalize()
            with contextlib.suppress(Exception):
                ds.stop_image_writer()
        self._clean_staging()
        if self._dirty:  # interrupted mid-publish: remove the stray files now if we can
            with contextlib.suppress(Exception):
                info = _read_info(self.root)
                if info is not None:
                    self._repair(info)
                    self._dirty = False

    # ------------------------------------------------------------------ repair

    def _repair(self, info: dict) -> None:
        """Delete everything in root that belongs to no committed episode; keep metadata consistent."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        root = self.root
        removed: list[str] = []
        for scratch in [root / "images", *(p for p in root.iterdir() if _TMPDIR_RE.fullmatch(p.name))]:
            if scratch.is_dir():
                shutil.rmtree(scratch, ignore_errors=True)
                removed.append(scratch.name + "/")
        n = int(info["total_episodes"])

        rows: list[dict[str, Any]] = []
        for path in sorted((root / _EPISODES_DIR).glob("*/*.parquet")):
            try:
                table = pq.read_table(path)
            except (OSError, pa.ArrowException):  # footer-less leftover of a killed write
                table = None
            keep = None if table is None else [int(i) < n for i in table.column("episode_index").to_pylist()]
            if table is None or not any(keep):
                path.unlink()
                removed.append(str(path.relative_to(root)))
                continue
            if not all(keep):
                table = table.filter(pa.array(keep))
                _atomic_write_parquet(table, path)
                removed.append(f"rows of {path.relative_to(root)}")
            rows.extend(table.drop_columns([c for c in table.column_names if c.startswith("stats/")]).to_pylist())
        rows.sort(key=lambda r: r["episode_index"])
        if [r["episode_index"] for r in rows] != list(range(n)):
            raise RuntimeError(
                f"{root}: info.json lists {n} episodes but meta/episodes holds "
                f"{len(rows)} of them; the dataset is damaged and cannot be resumed automatically."
            )

        data_rows: dict[Path, int] = {}
        for r in rows:
            rel = info["data_path"].format(chunk_index=r["data/chunk_index"], file_index=r["data/file_index"])
            data_rows[root / rel] = data_rows.get(root / rel, 0) + int(r["length"])
        for path in sorted((root / "data").glob("*/*.parquet")):
            if path not in data_rows:
                path.unlink()
                removed.append(str(path.relative_to(root)))
        for path, expected in data_rows.items():
            try:
                num_rows = pq.read_metadata(path).num_rows
            except Exception as err:
                raise RuntimeError(f"{root}: committed data file {path} is missing or damaged: {err}") from err
            if num_rows > expected:  # a LeRobot-shared file with rows of an uncommitted episode
                table = pq.read_table(path)
                mask = [int(i) < n for i in table.column("episode_index").to_pylist()]
                _atomic_write_parquet(table.filter(pa.array(mask)), path)
                removed.append(f"rows of {path.relative_to(root)}")
            elif num_rows < expected:
                raise RuntimeError(f"{root}: committed data file {path} holds {num_rows} < {expected} rows")

        video_keys = [k for k, ft in info["features"].items() if ft["dtype"] == "video"]
        if info.get("video_path"):
            for key in video_keys:
                wanted = {
                    root
                    / info["video_path"].format(
                        video_key=key,
                        chunk_index=r[f"videos/{key}/chunk_index"],
                        file_index=r[f"videos/{key}/file_index"],
                    )
                    for r in rows
                }
                for path in sorted((root / "videos" / key).glob("*/*.mp4")):
                    if path not in wanted:
                        path.unlink()
                        removed.append(str(path.relative_to(root)))
                lost = sorted(str(p) for p in wanted if not p.is_file())
                if lost:
                    raise RuntimeError(f"{root}: committed video files are missing: {lost}")

        if self._prune_tasks(info):  # tasks.parquet is published first: it may hold a discarded task
            removed.append("tasks of uncommitted episodes")
        if removed:
            logger.warning("Repaired %s: discarded leftovers of an interrupted write: %s", root, removed)
        if any(not r.endswith("/") for r in removed):
            # The discarded episode may already be in stats.json (published just before info.json).
            _recompute_stats(root, n)

        total_frames = sum(int(r["length"]) for r in rows)
        if int(info["total_frames"]) != total_frames:
            info["total_frames"] = total_frames
            _atomic_write_json(info, root / _INFO)

    def _prune_tasks(self, info: dict) -> bool:
        """Drop tasks beyond info's total_tasks (new tasks are appended, so committed indices stay)."""
        import pandas as pd

        path = self.root / _TASKS
        if not path.exists():
            return False
        tasks = pd.read_parquet(path)
        keep = tasks["task_index"] < int(info["total_tasks"])
        if keep.all():
            return False
        tmp = path.with_name(path.name + ".tmp")
        tasks[keep].to_parquet(tmp)
        _replace(tmp, path)
        return True

    def _repair_empty(self) -> None:
        """Clear an unreadable 0-episode dataset (info.json torn while being created)."""
        self._clean_staging()
        shutil.rmtree(self.root / "images", ignore_errors=True)
        for name in (_INFO, _STATS, _TASKS):
            with contextlib.suppress(FileNotFoundError):
                (self.root / name).unlink()

    def _remove_empty_dataset(self) -> None:
        """Undo the creation of a dataset that never got an episode (only the files we made)."""
        info = _read_info(self.root)
        if info is None or int(info["total_episodes"]) != 0:  # disk is the truth, not our counters
            return
        for name in (_INFO, _STATS, _TASKS):
            with contextlib.suppress(FileNotFoundError):
                (self.root / name).unlink()
        for sub in (_EPISODES_DIR, "meta", "data", "videos", "images"):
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
        except OSError as err:
            os.close(fd)
            raise RuntimeError(f"Another process is writing to the dataset at {self.root}.") from err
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


def _has_payload(root: Path) -> bool:
    return any(any((root / sub).rglob("*.parquet")) for sub in ("data", _EPISODES_DIR)) or any(
        (root / "videos").rglob("*.mp4")
    )


def _read_info(root: Path) -> dict | None:
    try:
        with open(root / _INFO) as f:
            info = json.load(f)
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    return info if isinstance(info, dict) and "total_episodes" in info else None


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):  # not supported everywhere (e.g. Windows)
        _fsync_file(path)


def _replace(src: Path, dst: Path) -> None:
    """Atomic, durable move of a complete file (fsync first so a power cut cannot reorder it)."""
    _fsync_file(src)
    os.replace(src, dst)


def _atomic_write_json(data: dict, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=4, ensure_ascii=False)
    _replace(tmp, path)


def _atomic_write_parquet(table: pa.Table, path: Path) -> None:
    import pyarrow.parquet as pq

    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp, compression="snappy")
    _replace(tmp, path)


def _recompute_stats(root: Path, num_episodes: int) -> None:
    """stats.json = aggregate of the per-episode stats LeRobot stores in meta/episodes."""
    import numpy as np
    import pyarrow.parquet as pq
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.utils import serialize_dict, unflatten_dict

    per_episode = []
    for path in sorted((root / _EPISODES_DIR).glob("*/*.parquet")):
        table = pq.read_table(path)
        cols = [c for c in table.column_names if c.startswith("stats/")]
        for row in table.select(["episode_index", *cols]).to_pylist():
            if int(row.pop("episode_index")) < num_episodes:
                flat = {k.removeprefix("stats/"): np.asarray(v) for k, v in row.items() if v is not None}
                per_episode.append(unflatten_dict(flat))
    if per_episode:
        _atomic_write_json(serialize_dict(aggregate_stats(per_episode)), root / _STATS)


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
