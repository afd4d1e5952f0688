"""Where play's scene changes end, from the state alone: the horizon of scene-change-bounded hindsight windows.

A change is a run of frames in which an object moves (a coordinate of the block by more than 1 mm or its
orientation, the sliding door or the drawer by more than 0.5 mm a frame) or a light toggles; pauses of up to `gap`
frames inside a run belong to it. For each frame t, `scene_change_horizons` gives the number of frames from t to
the end of the first change that ends at least `low` frames after t (capped at `cap`). A window that starts at t
and is no longer than that holds at most one finished change at its goal: the approach, the contact and the change
itself, which is what a test case's goal shows (one task done), while plain U{low..high} windows are either too
short to see an approach through or long enough to hold several changes in an order the goal does not tell.
No labels and no segmentation are used: only `observation.state`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

WINDOW_SAMPLINGS = ("uniform", "scene_change")  # how a hindsight window's kappa is drawn


def check_window_sampling(window_sampling: str) -> str:
    if window_sampling not in WINDOW_SAMPLINGS:
        raise ValueError(f"window_sampling {window_sampling!r} is not one of {WINDOW_SAMPLINGS}")
    return window_sampling

# The playground's object coordinates in observation.state (`lerobot_lfp.envs.scene.STATE_NAMES`) and how far
# each must move in one frame to count as moving.
MOVE_THRESHOLDS = {
    **{n: 1e-3 for n in ("block_x", "block_y", "block_z")},  # metres
    **{n: 5e-3 for n in ("block_qw", "block_qx", "block_qy", "block_qz")},  # quaternion components
    "door": 5e-4, "drawer": 5e-4,  # metres
    **{n: 0.5 for n in ("light_red", "light_green", "light_blue")},  # a toggle (0 <-> 1)
}


def object_thresholds(state_names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """(columns, thresholds) of the object coordinates in a state vector with these names; a clear error when
    some are missing."""
    names = list(state_names)
    missing = [n for n in MOVE_THRESHOLDS if n not in names]
    if missing:
        raise ValueError(f"scene-change windows need the playground's object coordinates in observation.state; "
                         f"missing {missing} among its names {names}")
    return (np.array([names.index(n) for n in MOVE_THRESHOLDS], dtype=np.int64),
            np.array(list(MOVE_THRESHOLDS.values()), dtype=np.float64))


def moving_frames(state: np.ndarray, columns: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """(N - 1,) bool: True where some object coordinate moves more than its threshold from frame i to i + 1."""
    d = np.abs(np.diff(np.asarray(state, dtype=np.float64)[:, columns], axis=0))
    return (d > thresholds).any(axis=1)


def change_ends(moving: np.ndarray, gap: int) -> np.ndarray:
    """Frame index just after each change's last moving frame (runs closer than `gap` frames are merged)."""
    idx = np.flatnonzero(moving)
    if not len(idx):
        return np.zeros(0, dtype=np.int64)
    breaks = np.flatnonzero(np.diff(idx) > gap)
    return (np.append(idx[breaks], idx[-1]) + 1).astype(np.int64)


def scene_change_horizons(state: np.ndarray, episode_from: Sequence[int], episode_to: Sequence[int],
                          columns: np.ndarray, thresholds: np.ndarray, low: int, cap: int, gap: int = 10,
                          changes: int = 1) -> np.ndarray:
    """(N,) int64: for each frame, the frames to the end of the first change ending >= `low` frames later, <= cap
    (`changes=2`: to the end of the change after that one, so a window holds two finished changes).

    Frames with no such change in their episode get `cap`. Episodes are [from, to) ranges of `state`'s rows.
    `thresholds` are in `state`'s units (divide by the normalizer's std for normalised states).
    """
    if changes < 1:
        raise ValueError(f"changes must be >= 1, got {changes}")
    if not 1 <= low <= cap:
        raise ValueError(f"need 1 <= low <= cap, got low={low}, cap={cap}")
    if gap < 0:
        raise ValueError(f"gap must be >= 0, got {gap}")
    out = np.full(len(state), cap, dtype=np.int64)
    for start, stop in zip(episode_from, episode_to, strict=True):
        start, stop = int(start), int(stop)
        ends = change_ends(moving_frames(state[start:stop], columns, thresholds), gap)
        if not len(ends):
            continue
        t = np.arange(stop - start)
        k = np.searchsorted(ends, t + low) + (changes - 1)  # the first change ending at or after t + low (or later)
        has = k < len(ends)
        out[start:stop] = np.where(has, np.minimum(ends[np.minimum(k, len(ends) - 1)] - t, cap), cap)
    return out


def stream_horizons(state: np.ndarray, episode_from: Sequence[int], episode_to: Sequence[int],
                    state_names: Sequence[str], low: int, cap: int, changes: int = 1) -> np.ndarray:
    """`scene_change_horizons` of raw (unnormalised) play whose state columns have these names."""
    return scene_change_horizons(state, episode_from, episode_to, *object_thresholds(state_names), low, cap,
                                 changes=changes)


def mix_compound_windows(horizons: np.ndarray, second: np.ndarray, share: float, seed: int | None = 0) -> np.ndarray:
    """Horizons with a random `share` of frames reaching to their second scene change (`second`) instead of the
    first: windows whose goal holds two changes, the compound goals' kind (`envs.scene_goals`)."""
    if not 0.0 <= share <= 1.0:
        raise ValueError(f"compound_window_share must be in [0, 1], got {share}")
    if share == 0.0:
        return horizons
    pick = np.random.default_rng(None if seed is None else seed + 1).random(len(horizons)) < share
    return np.where(pick, second, horizons)


def mix_short_windows(horizons: np.ndarray, share: float, short_cap: int, seed: int | None = 0) -> np.ndarray:
    """Horizons with a random `share` of frames capped at `short_cap`: windows starting there are short uniform ones
    (kappa ~ U{low..short_cap}), the rest reach to their scene change. The reference MLP's 50/50 goal mix
    (`benchmarks/gc_mlp_reference.py --event-mix`); the frames are chosen by `seed` (None: fresh each call)."""
    if not 0.0 <= share <= 1.0:
        raise ValueError(f"short_window_share must be in [0, 1], got {share}")
    if share == 0.0:
        return horizons
    short = np.random.default_rng(seed).random(len(horizons)) < share
    return np.where(short, np.minimum(horizons, short_cap), horizons)


def still_frames(state: np.ndarray, episode_from: Sequence[int], episode_to: Sequence[int],
                 columns: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """(N,) int64: for each frame t, how many frames after it show the same scene: the largest d such that no object
    moves from t to t + d and t + d lies in t's episode (0 while an object moves on from t, or at an episode's end).

    What a delayed hindsight goal may take (`InMemoryWindows`' `goal_delay_frames`): a frame up to d after the
    window's end shows the scene the window ended in, with the hand wherever play took it meanwhile.
    """
    out = np.zeros(len(state), dtype=np.int64)
    for start, stop in zip(episode_from, episode_to, strict=True):
        start, stop = int(start), int(stop)
        moving = np.flatnonzero(moving_frames(state[start:stop], columns, thresholds))  # motion from i to i + 1
        t = np.arange(stop - start)
        k = np.searchsorted(moving, t)  # the first motion at or after t; none: the episode's last frame bounds it
        bound = np.append(moving, stop - start - 1)  # past the last motion, the episode's last frame
        still = bound[k] - t
        out[start:stop] = still
    return out


def stream_still_frames(state: np.ndarray, episode_from: Sequence[int], episode_to: Sequence[int],
                        state_names: Sequence[str]) -> np.ndarray:
    """`still_frames` of raw (unnormalised) play whose state columns have these names."""
    return still_frames(state, episode_from, episode_to, *object_thresholds(state_names))
