"""Hindsight-goal windows from play, held in memory: the fast path for Play-LMP / Play-GCBC training.

Its parts: `frames` reads the state and action columns, `camera_cache` decodes the cameras into memory maps,
`window_hash` makes item i of an epoch the same window everywhere, `scene_changes` bounds scene-change windows.

LeRobot's own way to get a window (``LeRobotDataset(delta_timestamps=...)``) queries the Arrow table
frame by frame and, for cameras, seeks and decodes every frame of every window from the video
(~200-470 windows/s state-only here, ~20-30 with two 128 px cameras).  ``InMemoryWindows`` reads the dataset once:

* ``observation.state`` and ``action`` of every frame into two contiguous float32 tensors, straight
  from the parquet files with pyarrow (0.1-0.3 s for one hour of play here; ``LeRobotDataset.hf_dataset``
  columns in torch format take ~1 s per 9,000 frames, in numpy format ~35 s for the hour);
* each requested camera, decoded once with PyAV into a ``(N, H, W, 3)`` uint8 ``.npy`` memmap under
  ``cache_dir`` (default: this root's folder under ``lerobot-lfp cache``'s home, never inside the dataset
  root, see `lerobot_lfp.data.cache_home`), reused on later runs when its fingerprint (video
  files' sizes and mtimes, frame count, shape) still matches;
* episode boundaries (``dataset_from_index`` / ``dataset_to_index``), tasks, features and stats from
  the dataset's metadata.

A window is drawn as in the paper's hindsight relabelling: ``kappa ~ U{kappa_low..kappa_high}``, then
a start uniform over *all* valid ``(episode, start)`` pairs for that kappa (an episode of length
``L`` has ``L - kappa + 1`` of them), so no window crosses an episode boundary.  Every window is
padded to ``window_frames`` steps (default ``kappa_high``; the policies ask for ``kappa_high + 1`` so that
every window ends in padding and its kappa survives LeRobot's preprocessor as ``action_is_pad``): padded
steps repeat the window's last real frame (the goal), so ``x[..., kappa - 1, :]`` and ``x[..., -1, :]`` are
both the goal, and ``<key>_is_pad`` flags them.

Two ways to draw:

* ``ds[i]`` / ``ds.get_batch(indices)``: deterministic in ``(seed, epoch, i)`` through a counter-based
  hash (SplitMix64), so ``ds[i]`` is the same window in every process and DataLoader worker;
  ``set_epoch(e)`` gives a fresh set of windows.  ``len(ds)`` is the number of frames.
* ``ds.sample_batch(batch_size, generator)``: fresh windows from a ``torch.Generator``, the whole
  batch gathered with one tensor index per key (no Python loop per item): the training loop's path.
"""

from __future__ import annotations

import bisect
import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from lerobot_lfp.data.cache_home import dataset_cache_dir
from lerobot_lfp.data.camera_cache import load_or_build_image_cache, resolve_image_keys
from lerobot_lfp.data.frames import ACTION_KEY, STATE_KEY, read_frames
from lerobot_lfp.data.scene_changes import (
    check_window_sampling,
    mix_compound_windows,
    mix_short_windows,
    stream_horizons,
    stream_still_frames,
)
from lerobot_lfp.data.window_hash import MASK, splitmix64, splitmix64_int, uniform01

logger = logging.getLogger(__name__)


class InMemoryWindows(torch.utils.data.Dataset):
    """Variable-length (kappa) windows of a play dataset, padded to ``window_frames``, from RAM.

    Build it with :meth:`from_lerobot`.  Items follow LeRobot's batch layout: ``observation.state``
    ``(T, S)``, ``action`` ``(T, A)``, ``observation.images.<cam>`` ``(T, 3, H, W)`` float32 in [0, 1]
    (T = ``window_frames``), ``<key>_is_pad`` ``(T,)`` bool (True from
    step ``kappa`` on), ``window_length`` = kappa, ``episode_index``, ``frame_index`` (window start
    within its episode), ``index`` (global index of the start frame) and ``task`` (str).
    """

    def __init__(
        self,
        *,
        state: np.ndarray | torch.Tensor,
        action: np.ndarray | torch.Tensor,
        episode_from: Sequence[int],
        episode_to: Sequence[int],
        episode_index: Sequence[int] | None = None,
        frame_task_index: np.ndarray | None = None,
        tasks: Sequence[str] = ("",),
        fps: int = 30,
        features: dict | None = None,
        stats: dict | None = None,
        images: dict[str, np.ndarray] | None = None,
        image_paths: dict[str, Path] | None = None,
        kappa_low: int = 16,
        kappa_high: int = 32,
        seed: int = 0,
        root: Path | None = None,
        window_frames: int | None = None,
        max_kappa: np.ndarray | None = None,
        frame_arrays: dict[str, np.ndarray] | None = None,
        still: np.ndarray | None = None,
        goal_delay_frames: int = 0,
        goal_delay_share: float = 1.0,
    ):
        super().__init__()
        kappa_low, kappa_high = _check_kappas(kappa_low, kappa_high)
        self.kappa_low, self.kappa_high = kappa_low, kappa_high
        self.window_frames = kappa_high if window_frames is None else int(window_frames)
        if self.window_frames < kappa_high:
            raise ValueError(f"window_frames ({self.window_frames}) must be >= kappa_high ({kappa_high})")
        self.seed = int(seed)
        self.epoch = 0
        self.root = root
        self.fps = int(fps)
        self.features = dict(features or {})
        self.stats = stats or {}

        self.state = torch.from_numpy(np.require(np.asarray(state, dtype=np.float32), requirements="CW"))
        self.action = torch.from_numpy(np.require(np.asarray(action, dtype=np.float32), requirements="CW"))
        if self.state.ndim != 2 or self.action.ndim != 2 or len(self.state) != len(self.action):
            raise ValueError(
                f"state and action must be (N, D) arrays of the same N, got {tuple(self.state.shape)} "
                f"and {tuple(self.action.shape)}"
            )
        n_total = len(self.state)
        ep_from = np.asarray(episode_from, dtype=np.int64)
        ep_to = np.asarray(episode_to, dtype=np.int64)
        if ep_from.shape != ep_to.shape or ep_from.ndim != 1 or len(ep_from) == 0:
            raise ValueError(f"need one (from, to) pair per episode, got {ep_from.shape} and {ep_to.shape}")
        if (ep_from < 0).any() or (ep_to > n_total).any() or (ep_to <= ep_from).any():
            raise ValueError(f"episode boundaries must satisfy 0 <= from < to <= {n_total} (the number of frames)")
        self.episode_from = torch.from_numpy(ep_from)
        self.episode_to = torch.from_numpy(ep_to)
        self.episode_length = self.episode_to - self.episode_from
        self.episode_ids = torch.as_tensor(
            np.arange(len(ep_from)) if episode_index is None else np.asarray(episode_index, dtype=np.int64)
        )
        self.tasks = list(tasks)
        self.frame_task_index = (
            torch.zeros(n_total, dtype=torch.int64)
            if frame_task_index is None
            else torch.as_tensor(np.asarray(frame_task_index, dtype=np.int64))
        )
        # Per-frame (N, ...) arrays served per window under their own keys, like the state (e.g. a frozen camera
        # encoder's embeddings, `lerobot_lfp.vision.embedding_cache`).
        self.frame_arrays = {key: torch.from_numpy(np.require(np.asarray(a, dtype=np.float32), requirements="CW"))
                             for key, a in (frame_arrays or {}).items()}
        for key, arr in self.frame_arrays.items():
            if len(arr) != len(self.state):
                raise ValueError(f"frame array {key!r} has {len(arr)} frames; the dataset has {len(self.state)}")
        self.images: dict[str, np.ndarray] = dict(images or {})
        self._image_paths = dict(image_paths or {})
        for key, arr in self.images.items():
            if arr.ndim != 4 or arr.shape[0] != n_total or arr.shape[-1] != 3:
                raise ValueError(f"camera {key!r} array must be (N={n_total}, H, W, 3), got {arr.shape}")
        self.image_keys = list(self.images)

        longest = int(self.episode_length.max())
        if longest < kappa_low:
            raise ValueError(
                f"every episode is shorter than kappa_low={kappa_low}: the longest has {longest} frames "
                f"({len(ep_from)} episodes); lower kappa_low or record longer episodes"
            )
        # Feasible kappas: those with at least one valid start (all of them unless an episode is short).
        self.kappa_max_feasible = min(kappa_high, longest)
        if self.kappa_max_feasible < kappa_high:
            logger.warning(
                "the longest episode has %d frames < kappa_high=%d: kappa is drawn from %d..%d",
                longest, kappa_high, kappa_low, self.kappa_max_feasible,
            )
        kappas = np.arange(kappa_low, self.kappa_max_feasible + 1)
        lengths = self.episode_length.numpy()
        starts = np.clip(lengths[None, :] - kappas[:, None] + 1, 0, None)  # (K, E) valid starts per episode
        cum = np.zeros((len(kappas), len(lengths) + 1), dtype=np.int64)
        np.cumsum(starts, axis=1, out=cum[:, 1:])
        self._valid_starts = torch.from_numpy(starts)  # (K, E)
        self._cum_starts = torch.from_numpy(cum)  # (K, E + 1): (episode, start) pairs before episode e
        self._num_pairs = self._cum_starts[:, -1].clone()  # (K,) all valid (episode, start) pairs per kappa
        self._steps = torch.arange(self.window_frames)
        # Plain-Python / numpy copies for the one-item path (__getitem__).
        self._cum_lists = [row.tolist() for row in cum]
        self._ep_from_list = ep_from.tolist()
        self._offsets = np.minimum(np.arange(self.window_frames)[None, :], kappas[:, None] - 1)  # (K, T) pad = goal
        self.bounded = max_kappa is not None
        if self.bounded:
            self._init_bounded(np.asarray(max_kappa), ep_from, ep_to)
        self._init_goal_delays(still, goal_delay_frames, goal_delay_share)

    def _init_goal_delays(self, still: np.ndarray | None, frames: int, share: float) -> None:
        """Delayed hindsight goals: `share` of the windows take their goal d ~ U{1..min(frames, still[end])} frames
        after their last frame `end`, where `still[end]` (`scene_changes.still_frames`) is how long the scene stays
        as it is after it; the goal goes into the window's last step, which must always be padding."""
        if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 0:
            raise ValueError(f"goal_delay_frames must be an integer >= 0, got {frames!r}")
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"goal_delay_share must be in [0, 1], got {share}")
        self.goal_delay_frames, self.goal_delay_share = int(frames), float(share)
        self.still = None
        if not self.goal_delay_frames:
            return
        if self.window_frames <= self.kappa_max_feasible:
            raise ValueError(f"goal_delay_frames={frames} puts the delayed goal in each window's last step, which "
                             f"must be padding: need window_frames > kappa_high, got window_frames="
                             f"{self.window_frames}, kappa_high={self.kappa_high}")
        if still is None or np.shape(still) != (len(self.state),):
            raise ValueError(f"goal_delay_frames={frames} needs `still`, one count per frame of how long the scene "
                             f"stays still after it, shape ({len(self.state)},); got "
                             f"{None if still is None else np.shape(still)}")
        self.still = torch.as_tensor(np.asarray(still, dtype=np.int64))

    def _init_bounded(self, max_kappa: np.ndarray, ep_from: np.ndarray, ep_to: np.ndarray) -> None:
        """Per-frame kappa caps: a window starts at any frame with kappa_low frames left in its episode and
        draws kappa ~ U{kappa_low..min(max_kappa[start], kappa_high, frames left)}."""
        if max_kappa.shape != (len(self.state),):
            raise ValueError(f"max_kappa must hold one cap per frame, shape ({len(self.state)},), "
                             f"got {max_kappa.shape}")
        eps, offsets, highs = [], [], []
        for e, (a, b) in enumerate(zip(ep_from.tolist(), ep_to.tolist(), strict=True)):
            n_starts = b - a - self.kappa_low + 1
            if n_starts <= 0:
                continue
            off = np.arange(n_starts)
            left = b - a - off
            eps.append(np.full(n_starts, e))
            offsets.append(off)
            highs.append(np.clip(np.minimum(max_kappa[a:a + n_starts], left), self.kappa_low,
                                 self.kappa_max_feasible))
        self._bounded_ep = torch.from_numpy(np.concatenate(eps).astype(np.int64))
        self._bounded_start = torch.from_numpy(np.concatenate(offsets).astype(np.int64))
        self._bounded_high = torch.from_numpy(np.concatenate(highs).astype(np.int64))

    def _bounded_windows(self, u_start: torch.Tensor, u_kappa: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """Uniform draws in [0, 1) -> (kappa, episode position, start) of scene-change-bounded windows."""
        n = len(self._bounded_ep)
        r = torch.minimum((u_start * n).long(), torch.tensor(n - 1))
        high = self._bounded_high[r]
        span = high - self.kappa_low + 1
        kappa = self.kappa_low + torch.minimum((u_kappa * span.double()).long(), span - 1)
        return kappa, self._bounded_ep[r], self._bounded_start[r]

    # ------------------------------------------------------------------------------------------------
    # Construction from a LeRobot dataset
    # ------------------------------------------------------------------------------------------------
    @classmethod
    def from_lerobot(
        cls,
        repo_id: str,
        root: str | Path,
        image_keys: Sequence[str] | None = None,
        cache_dir: str | Path | None = None,
        video_backend: str = "pyav",
        *,
        kappa_low: int = 16,
        kappa_high: int = 32,
        seed: int = 0,
        episodes: Sequence[int] | None = None,
        window_frames: int | None = None,
        window_sampling: str = "uniform",
        short_window_share: float = 0.0,
        short_kappa_high: int = 33,
        frame_arrays: dict[str, np.ndarray] | None = None,
        goal_delay_frames: int = 0,
        goal_delay_share: float = 1.0,
        compound_window_share: float = 0.0,
    ) -> InMemoryWindows:
        """Load a LeRobot v3.0 dataset stored at ``root`` (no network).

        ``image_keys``: cameras to load, as ``observation.images.<cam>`` or ``<cam>``; None = state only.
        ``episodes``: a subset of episode indices (e.g. a train/validation split); None = all.
        ``window_sampling``: "uniform" (kappa ~ U{kappa_low..kappa_high}, the paper's) or "scene_change"
        (kappa bounded by the end of the first scene change after the start, `lerobot_lfp.data.scene_changes`);
        with scene-change windows, `short_window_share` of the start frames draw kappa up to `short_kappa_high` only.
        ``frame_arrays``: extra (N, ...) arrays over all of the dataset's frames, served per window under their keys.
        ``goal_delay_frames`` > 0: `goal_delay_share` of the windows take a goal up to that many frames after their
        end while no object moves (`scene_changes.still_frames`; needs the playground's object coordinates).
        ``compound_window_share``: with scene-change windows, that share of the start frames reach to the end of
        their second scene change (before the short windows are mixed in).
        """
        from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

        _check_kappas(kappa_low, kappa_high)  # fail before any I/O
        check_window_sampling(window_sampling)
        if compound_window_share and window_sampling != "scene_change":
            raise ValueError(f"compound_window_share={compound_window_share} reaches to the second scene change; "
                             f"window_sampling is {window_sampling!r}, not 'scene_change'")
        root = Path(root)
        if not (root / "meta" / "info.json").is_file():
            raise FileNotFoundError(f"no LeRobot dataset at {root} (missing meta/info.json)")
        if video_backend != "pyav":
            raise ValueError(f"video_backend must be 'pyav' (the cache is decoded with PyAV), got {video_backend!r}")
        meta = LeRobotDatasetMetadata(repo_id, root=root)
        features = meta.features
        for key in (STATE_KEY, ACTION_KEY):
            if key not in features:
                raise ValueError(
                    f"dataset at {root} has no {key!r} feature; it has: {sorted(features)}"
                )
        cams = resolve_image_keys(image_keys, features)

        t0 = time.perf_counter()
        state, action, task_index = read_frames(root, meta)
        load_s = time.perf_counter() - t0

        eps = meta.episodes
        ep_ids = np.asarray(eps["episode_index"], dtype=np.int64)
        ep_from = np.asarray(eps["dataset_from_index"], dtype=np.int64)
        ep_to = np.asarray(eps["dataset_to_index"], dtype=np.int64)
        if episodes is not None:
            wanted = [int(e) for e in episodes]
            missing = sorted(set(wanted) - set(ep_ids.tolist()))
            if missing:
                raise ValueError(f"episodes {missing} not in the dataset (it has episodes 0..{len(ep_ids) - 1})")
            sel = np.isin(ep_ids, wanted)
            ep_ids, ep_from, ep_to = ep_ids[sel], ep_from[sel], ep_to[sel]
        max_kappa = None
        if window_sampling == "scene_change":
            names = features[STATE_KEY].get("names") or []
            max_kappa = stream_horizons(state, ep_from, ep_to, names, kappa_low, kappa_high)
            if compound_window_share:
                second = stream_horizons(state, ep_from, ep_to, names, kappa_low, kappa_high, changes=2)
                max_kappa = mix_compound_windows(max_kappa, second, compound_window_share, seed)
            max_kappa = mix_short_windows(max_kappa, short_window_share, short_kappa_high, seed)
        still = None
        if goal_delay_frames:
            still = stream_still_frames(state, ep_from, ep_to, features[STATE_KEY].get("names") or [])

        images, paths = {}, {}
        t1 = time.perf_counter()
        cache = Path(cache_dir) if cache_dir is not None else (dataset_cache_dir(root) if cams else None)
        for key in cams:
            images[key], paths[key] = load_or_build_image_cache(root, meta, key, cache)
        cache_s = time.perf_counter() - t1

        tasks_df = meta.tasks  # indexed by task string, column task_index
        tasks = [""] * (int(tasks_df["task_index"].max()) + 1 if len(tasks_df) else 1)
        for name, row in tasks_df.iterrows():
            tasks[int(row["task_index"])] = str(name)

        ds = cls(
            state=state,
            action=action,
            episode_from=ep_from,
            episode_to=ep_to,
            episode_index=ep_ids,
            frame_task_index=task_index,
            tasks=tasks,
            fps=meta.fps,
            features=features,
            stats=meta.stats,
            images=images,
            image_paths=paths,
            kappa_low=kappa_low,
            kappa_high=kappa_high,
            seed=seed,
            root=root,
            window_frames=window_frames,
            max_kappa=max_kappa,
            frame_arrays=frame_arrays,
            still=still,
            goal_delay_frames=goal_delay_frames,
            goal_delay_share=goal_delay_share,
        )
        ds.repo_id = repo_id
        ds.load_seconds = load_s
        ds.image_cache_seconds = cache_s
        return ds

    # ------------------------------------------------------------------------------------------------
    # Meta-like attributes
    # ------------------------------------------------------------------------------------------------
    @property
    def num_frames(self) -> int:
        """Frames in the selected episodes (= ``len(self)``, windows per epoch)."""
        return int(self.episode_length.sum())

    @property
    def num_episodes(self) -> int:
        return len(self.episode_from)

    @property
    def camera_keys(self) -> list[str]:
        return list(self.image_keys)

    def set_epoch(self, epoch: int) -> None:
        """Windows of ``ds[i]`` depend on (seed, epoch, i): call once per epoch for fresh windows."""
        self.epoch = int(epoch)

    def nbytes(self) -> dict[str, int]:
        """Bytes held: ``ram`` (state, action and index tensors) and ``memmap`` (camera caches on disk)."""
        ram = sum(t.numel() * t.element_size() for t in (self.state, self.action, self.frame_task_index))
        return {"ram": int(ram), "memmap": int(sum(a.nbytes for a in self.images.values()))}

    def __len__(self) -> int:
        return self.num_frames

    @property
    def _bound_note(self) -> str:
        return " bounded by scene changes" if self.bounded else ""

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(frames={self.num_frames}, episodes={self.num_episodes}, fps={self.fps}, "
            f"kappa={self.kappa_low}..{self.kappa_high}{self._bound_note}, cameras={self.image_keys}, seed={self.seed})"
        )

    # ------------------------------------------------------------------------------------------------
    # Drawing windows
    # ------------------------------------------------------------------------------------------------
    def _pairs_to_windows(self, kappa: torch.Tensor, r: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """kappa (B,) and pair rank r (B,) in [0, num_pairs[kappa]) -> episode position (B,), start (B,)."""
        row = kappa - self.kappa_low
        cum = self._cum_starts[row]  # (B, E + 1)
        ep = torch.searchsorted(cum, r.unsqueeze(1), right=True).squeeze(1) - 1
        start = r - cum.gather(1, ep.unsqueeze(1)).squeeze(1)
        return ep, start

    def draw(self, indices: Sequence[int] | np.ndarray | torch.Tensor) -> tuple[torch.Tensor, ...]:
        """The windows of items ``indices`` this epoch: (kappa, episode position, start), each (B,) int64."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        n = len(self)
        if ((idx < -n) | (idx >= n)).any():
            bad = idx[(idx < -n) | (idx >= n)][0]
            raise IndexError(f"index {bad} out of range for {n} windows")
        idx = np.where(idx < 0, idx + n, idx).astype(np.uint64)
        with np.errstate(over="ignore"):
            key = splitmix64(splitmix64(np.array([self.seed & MASK], dtype=np.uint64)) ^ np.uint64(self.epoch & MASK))
            h = splitmix64(key ^ idx)
            u_kappa = uniform01(splitmix64(h ^ np.uint64(0x1)))
            u_start = uniform01(splitmix64(h ^ np.uint64(0x2)))
        if self.bounded:
            return self._bounded_windows(torch.from_numpy(u_start), torch.from_numpy(u_kappa))
        n_kappas = self.kappa_max_feasible - self.kappa_low + 1
        kappa = torch.from_numpy(self.kappa_low + np.minimum((u_kappa * n_kappas).astype(np.int64), n_kappas - 1))
        pairs = self._num_pairs[kappa - self.kappa_low]
        r = torch.minimum((torch.from_numpy(u_start) * pairs.double()).long(), pairs - 1)
        ep, start = self._pairs_to_windows(kappa, r)
        return kappa, ep, start

    def _hashed_delay_uniforms(self, indices: Sequence[int] | np.ndarray | torch.Tensor) -> torch.Tensor | None:
        """(2, B) uniforms of items ``indices`` this epoch for their goal delays (share, length); None when off."""
        if self.still is None:
            return None
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        idx = np.where(idx < 0, idx + len(self), idx).astype(np.uint64)
        with np.errstate(over="ignore"):
            key = splitmix64(splitmix64(np.array([self.seed & MASK], dtype=np.uint64)) ^ np.uint64(self.epoch & MASK))
            h = splitmix64(key ^ idx)
            u = np.stack([uniform01(splitmix64(h ^ np.uint64(0x3))), uniform01(splitmix64(h ^ np.uint64(0x4)))])
        return torch.from_numpy(u)

    def _goal_delays(self, last: torch.Tensor, u: torch.Tensor | None) -> torch.Tensor | None:
        """(B,) frames from each window's last frame (global index `last`) to its goal: d ~ U{1..min(
        goal_delay_frames, still[last])} for the windows with u[0] < goal_delay_share, else 0; None when off."""
        if self.still is None or u is None:
            return None
        cap = self.still[last].clamp(max=self.goal_delay_frames)
        delay = 1 + torch.minimum((u[1] * cap.double()).long(), (cap - 1).clamp(min=0))
        return torch.where((u[0] < self.goal_delay_share) & (cap > 0), delay, torch.zeros_like(delay))

    def _draw_random(self, batch_size: int, generator: torch.Generator | None) -> tuple[torch.Tensor, ...]:
        if self.bounded:
            u = torch.rand(2, batch_size, dtype=torch.float64, generator=generator)
            return self._bounded_windows(u[0], u[1])
        kappa = torch.randint(self.kappa_low, self.kappa_max_feasible + 1, (batch_size,), generator=generator)
        pairs = self._num_pairs[kappa - self.kappa_low]
        u = torch.rand(batch_size, dtype=torch.float64, generator=generator)
        r = torch.minimum((u * pairs.double()).long(), pairs - 1)
        ep, start = self._pairs_to_windows(kappa, r)
        return kappa, ep, start

    def _gather(
        self,
        kappa: torch.Tensor,
        ep: torch.Tensor,
        start: torch.Tensor,
        *,
        with_images: bool,
        image_dtype: torch.dtype = torch.float32,
        reuse: dict | None = None,
        delay_u: torch.Tensor | None = None,
    ) -> dict[str, Any]:
        first = self.episode_from[ep] + start  # global index of the window's first frame
        offsets = torch.minimum(self._steps.unsqueeze(0), (kappa - 1).unsqueeze(1))  # (B, T): pad = goal
        gidx = first.unsqueeze(1) + offsets
        delay = self._goal_delays(first + kappa - 1, delay_u)
        goal = None
        if delay is not None:  # the last step (always padding) holds the delayed goal
            goal = first + kappa - 1 + delay
            gidx[:, -1] = goal
        pad = self._steps.unsqueeze(0) >= kappa.unsqueeze(1)
        gidx_np = gidx.numpy()
        batch: dict[str, Any] = {  # np.take: one gather per key, ~3x faster than torch indexing here
            STATE_KEY: torch.from_numpy(np.take(self.state.numpy(), gidx_np, axis=0)),
            ACTION_KEY: torch.from_numpy(np.take(self.action.numpy(), gidx_np, axis=0)),
            f"{STATE_KEY}_is_pad": pad,
            f"{ACTION_KEY}_is_pad": pad.clone(),
            "window_length": kappa,
            "episode_index": self.episode_ids[ep],
            "frame_index": start,
            "index": first,
        }
        for key, arr in self.frame_arrays.items():
            batch[key] = torch.from_numpy(np.take(arr.numpy(), gidx_np, axis=0))
        if delay is not None:
            batch["goal_delay"] = delay
        if with_images:
            for key in self.image_keys:
                buf = reuse.get(key) if reuse is not None else None
                batch[key] = self._gather_images(key, first, kappa, image_dtype, buf, goal)
                batch[f"{key}_is_pad"] = pad.clone()
        task_idx = self.frame_task_index[first].tolist()
        batch["task"] = [self.tasks[t] for t in task_idx]
        return batch

    def _gather_images(
        self, key: str, first: torch.Tensor, kappa: torch.Tensor, dtype: torch.dtype, buf: torch.Tensor | None = None,
        goal: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """(B, T, 3, H, W): the kappa real frames read from the memmap, padded steps repeat the window's last frame;
        with `goal` (B,) global indices, the last step is that frame (a delayed goal)."""
        arr = self._image_array(key)
        b, t = len(first), self.window_frames
        h, w = arr.shape[1], arr.shape[2]
        shape = (b, t, 3, h, w)
        if buf is not None and tuple(buf.shape) == shape and buf.dtype == dtype and buf.device.type == "cpu":
            out = buf  # a fresh 768 MiB tensor per batch costs as much in page faults as filling it
        else:
            out = torch.empty(shape, dtype=dtype)
        out_np = out.numpy()
        # numpy, not torch, for the HWC -> CHW copy: torch's intra-op threads make this 10-20x slower on a
        # busy 2-core machine. x / 255 in float32 (not x * (1 / 255)) gives LeRobot's values bit for bit.
        for j in range(b):  # one contiguous memmap slice per window: a sequential read
            s, k = int(first[j]), int(kappa[j])
            src = arr[s : s + k].transpose(0, 3, 1, 2)
            if dtype.is_floating_point:
                np.divide(src, out_np.dtype.type(255), out=out_np[j, :k], casting="unsafe")
            else:
                np.copyto(out_np[j, :k], src, casting="unsafe")
            if k < t:
                out_np[j, k:] = out_np[j, k - 1]
            if goal is not None:
                g = int(goal[j])
                src = arr[g : g + 1].transpose(0, 3, 1, 2)
                if dtype.is_floating_point:
                    np.divide(src, out_np.dtype.type(255), out=out_np[j, t - 1 :], casting="unsafe")
                else:
                    np.copyto(out_np[j, t - 1 :], src, casting="unsafe")
        return out

    def _image_array(self, key: str) -> np.ndarray:
        arr = self.images.get(key)
        if arr is None:  # dropped by pickling (DataLoader spawn workers): reopen the memmap
            arr = np.load(self._image_paths[key], mmap_mode="r")
            self.images[key] = arr
        return arr

    def get_batch(self, indices: Sequence[int] | np.ndarray | torch.Tensor, *, with_images: bool = True) -> dict:
        """Items ``indices`` stacked (the same windows as ``[self[i] for i in indices]``), vectorised."""
        kappa, ep, start = self.draw(indices)
        return self._gather(kappa, ep, start, with_images=with_images, delay_u=self._hashed_delay_uniforms(indices))

    def sample_batch(
        self,
        batch_size: int,
        generator: torch.Generator | None = None,
        *,
        with_images: bool = True,
        image_dtype: torch.dtype = torch.float32,
        out: dict | None = None,
    ) -> dict:
        """``batch_size`` fresh windows drawn with ``generator``, gathered with one index per key.

        State and action come from one ``np.take`` gather each; cameras (when loaded and
        ``with_images``) from one contiguous memmap slice per window.  ``image_dtype=torch.uint8``
        skips the conversion (4x less memory; convert on the accelerator).  ``out``: a previous batch
        whose camera tensors may be overwritten (same size and dtype), saving their allocation; only
        pass it once that batch is no longer used (e.g. after a synchronous copy to the GPU).
        """
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        if image_dtype not in (torch.float32, torch.float16, torch.float64, torch.uint8):
            raise ValueError(f"image_dtype must be torch.float32, float16, float64 or uint8, got {image_dtype}")
        kappa, ep, start = self._draw_random(int(batch_size), generator)
        delay_u = (torch.rand(2, int(batch_size), dtype=torch.float64, generator=generator)
                   if self.still is not None else None)
        return self._gather(kappa, ep, start, with_images=with_images, image_dtype=image_dtype, reuse=out,
                            delay_u=delay_u)

    def _draw_one(self, i: int) -> tuple[int, int, int]:
        """``draw([i])`` in plain Python integers (the same numbers, ~10x less overhead per item)."""
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"index {i} out of range for {n} windows")
        if i < 0:
            i += n
        if self.bounded:
            return tuple(int(x[0]) for x in self.draw([i]))
        key = splitmix64_int(splitmix64_int(self.seed & MASK) ^ (self.epoch & MASK))
        h = splitmix64_int(key ^ i)
        u_kappa = (splitmix64_int(h ^ 1) >> 11) * (1.0 / 9007199254740992.0)
        u_start = (splitmix64_int(h ^ 2) >> 11) * (1.0 / 9007199254740992.0)
        n_kappas = self.kappa_max_feasible - self.kappa_low + 1
        row = min(int(u_kappa * n_kappas), n_kappas - 1)
        cum = self._cum_lists[row]
        pairs = cum[-1]
        r = min(int(u_start * float(pairs)), pairs - 1)
        ep = bisect.bisect_right(cum, r) - 1
        return self.kappa_low + row, ep, r - cum[ep]

    def __getitem__(self, i: int) -> dict[str, Any]:
        if self.still is not None:  # delayed goals: the vectorised path's window, as one item
            batch = self.get_batch([int(i)])
            return {key: value[0] for key, value in batch.items()}
        kappa, ep, start = self._draw_one(int(i))
        first = int(self._ep_from_list[ep]) + start
        gidx = self._offsets[kappa - self.kappa_low] + first
        pad = self._steps >= kappa
        item: dict[str, Any] = {
            STATE_KEY: torch.from_numpy(np.take(self.state.numpy(), gidx, axis=0)),
            ACTION_KEY: torch.from_numpy(np.take(self.action.numpy(), gidx, axis=0)),
            f"{STATE_KEY}_is_pad": pad,
            f"{ACTION_KEY}_is_pad": pad.clone(),
            "window_length": torch.tensor(kappa),
            "episode_index": self.episode_ids[ep].clone(),
            "frame_index": torch.tensor(start),
            "index": torch.tensor(first),
        }
        for key, arr in self.frame_arrays.items():
            item[key] = torch.from_numpy(np.take(arr.numpy(), gidx, axis=0))
        if self.image_keys:
            t_first, t_kappa = torch.tensor([first]), torch.tensor([kappa])
            for key in self.image_keys:
                item[key] = self._gather_images(key, t_first, t_kappa, torch.float32)[0]
                item[f"{key}_is_pad"] = pad.clone()
        item["task"] = self.tasks[int(self.frame_task_index[first])]
        return item

    # DataLoader workers started with "spawn"/"forkserver" pickle the dataset: don't pickle the memmaps.
    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["images"] = {}
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)


# ----------------------------------------------------------------------------------------------------
# Helpers
# ----------------------------------------------------------------------------------------------------
def _check_kappas(kappa_low: int, kappa_high: int) -> tuple[int, int]:
    for name, v in (("kappa_low", kappa_low), ("kappa_high", kappa_high)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"{name} must be an integer, got {v!r}")
    if kappa_low < 2:
        raise ValueError(f"kappa_low must be >= 2 (a window needs a current frame and a goal frame), got {kappa_low}")
    if kappa_low > kappa_high:
        raise ValueError(f"kappa_low ({kappa_low}) must be <= kappa_high ({kappa_high})")
    return int(kappa_low), int(kappa_high)


