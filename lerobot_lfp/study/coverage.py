"""Coverage of the interaction space (the paper's Fig. 2c): distinct quantized object states against time.

A cell is the quantized state of everything the robot can change: the block's position (5 cm bins) and
whether it stands upright, the door and drawer (2 cm bins) and the three lights. Counting the distinct cells
a stream visits, in the order it was collected, gives coverage against collection time.
"""

from __future__ import annotations

import numpy as np

from lerobot_lfp.envs.scene import STATE_NAMES

BLOCK_BIN_M = 0.05
ARTICULATION_BIN_M = 0.02
UPRIGHT_COS = np.cos(np.deg2rad(30))
_IDX = {n: i for i, n in enumerate(STATE_NAMES)}


def cells(states: np.ndarray) -> np.ndarray:
    """(T, 30) observation.state -> (T, 9) integer cell coordinates."""
    s = np.asarray(states, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != len(STATE_NAMES):
        raise ValueError(f"states must be (T, {len(STATE_NAMES)}) observation.state rows, got {s.shape}")
    block = np.floor(s[:, [_IDX["block_x"], _IDX["block_y"], _IDX["block_z"]]] / BLOCK_BIN_M)
    qx, qy = s[:, _IDX["block_qx"]], s[:, _IDX["block_qy"]]
    up_z = 1 - 2 * (qx * qx + qy * qy)  # world-z component of the block's long (local z) axis
    upright = (np.abs(up_z) > UPRIGHT_COS)[:, None]
    art = np.floor(s[:, [_IDX["door"], _IDX["drawer"]]] / ARTICULATION_BIN_M)
    lights = s[:, [_IDX["light_red"], _IDX["light_green"], _IDX["light_blue"]]] > 0.5
    return np.concatenate([block, upright, art, lights], axis=1).astype(np.int64)


def coverage_curve(states: np.ndarray, fps: float, points: int = 50) -> dict:
    """Distinct cells visited after t minutes of the stream, at `points` evenly spaced times."""
    c = cells(states)
    _, first = np.unique(c, axis=0, return_index=True)
    first_seen = np.sort(first)
    t_end = len(c) / fps / 60
    minutes = np.linspace(t_end / points, t_end, points)
    counts = np.searchsorted(first_seen, minutes * 60 * fps, side="right")
    return {"minutes": minutes.tolist(), "cells": counts.astype(int).tolist(), "total_minutes": t_end,
            "total_cells": int(len(first_seen))}


def cells_at(curve: dict, minutes: float) -> int:
    """Cells visited by `minutes` into the stream (the last point at or before it)."""
    m = np.asarray(curve["minutes"])
    i = np.searchsorted(m, minutes + 1e-9, side="right") - 1
    return int(curve["cells"][i]) if i >= 0 else 0


def compare(curves: dict[str, dict]) -> dict:
    """Cells of each source at the shortest stream's length, and play's ratio to the others there."""
    t = min(c["total_minutes"] for c in curves.values())
    at = {name: cells_at(c, t) for name, c in curves.items()}
    out = {"at_minutes": round(t, 2), "cells": at}
    if "play" in at:
        out["play_vs"] = {n: (at["play"] / v if v else None) for n, v in at.items() if n != "play"}
    return out
