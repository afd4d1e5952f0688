"""Coverage of the interaction space (the paper's Fig. 2c): distinct quantized object states against time.

A cell is the quantized state of everything the robot can change: the block's position (5 cm bins) and
whether it stands upright, the door and drawer (2 cm bins) and the three lights. Counting the distinct cells
a stream visits, in the order it was collected, gives coverage against collection time.

Demos start each episode from a freshly sampled scene, which costs no time in simulation; the paper's
operators reset the desk by hand between demos. `demo_reset_seconds` charges each demo what the scripted
expert needs to restore a random scene: move the block once (a pick-and-place, `put_in_shelf`), move the
door and the drawer once each, and press the 1.5 buttons whose lamps a fresh scene changes on average (each
lamp is on or off at random), timed from the expert's own rollouts. Coverage is reported with and without it.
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


RESET_MOVES = {"put_in_shelf": 1.0, "open_sliding": 0.5, "close_sliding": 0.5, "open_drawer": 0.5,
               "close_drawer": 0.5, "push_red_button": 0.5, "push_green_button": 0.5, "push_blue_button": 0.5}


def demo_reset_seconds(seeds: int = 10) -> float:
    """Seconds the scripted expert needs to restore a random scene: the weighted mean steps of RESET_MOVES."""
    from lerobot_lfp.envs.controller import CONTROL_HZ, EndEffectorController
    from lerobot_lfp.envs.scene import Scene
    from lerobot_lfp.envs.test_cases import make_test_case

    scene = Scene()
    controller = EndEffectorController(scene)
    steps = 0.0
    for task, weight in RESET_MOVES.items():
        steps += weight * np.mean([make_test_case(scene, controller, task, i, "train").expert_steps
                                   for i in range(seeds)])
    return float(steps / CONTROL_HZ)


def coverage_curve(states: np.ndarray, fps: float, points: int = 50, episode_lengths: list[int] | None = None,
                   reset_seconds: float = 0.0) -> dict:
    """Distinct cells visited after t minutes of the stream, at `points` evenly spaced times.

    With `reset_seconds`, every episode after the first starts that much later (the time to reset the scene).
    """
    c = cells(states)
    _, first = np.unique(c, axis=0, return_index=True)
    first_seen = np.sort(first).astype(np.float64)
    frames_end = float(len(c))
    if reset_seconds > 0:
        if episode_lengths is None or sum(episode_lengths) != len(c):
            raise ValueError(f"reset_seconds needs episode_lengths summing to the {len(c)} frames, got "
                             f"{None if episode_lengths is None else sum(episode_lengths)}")
        starts = np.cumsum([0, *episode_lengths[:-1]])
        resets_before = np.searchsorted(starts, first_seen, side="right") - 1  # episodes started before it
        first_seen = first_seen + resets_before * reset_seconds * fps
        frames_end += (len(episode_lengths) - 1) * reset_seconds * fps
    t_end = frames_end / fps / 60
    minutes = np.linspace(t_end / points, t_end, points)
    counts = np.searchsorted(first_seen, minutes * 60 * fps, side="right")
    return {"minutes": minutes.tolist(), "cells": counts.astype(int).tolist(), "total_minutes": t_end,
            "total_cells": int(len(first_seen)), "reset_seconds": reset_seconds}


def cells_at(curve: dict, minutes: float) -> int:
    """Cells visited by `minutes` into the stream (the last point at or before it)."""
    m = np.asarray(curve["minutes"])
    i = np.searchsorted(m, minutes + 1e-9, side="right") - 1
    return int(curve["cells"][i]) if i >= 0 else 0


def compare(curves: dict[str, dict]) -> dict:
    """Cells of each source at the shortest stream's length, and play's ratio to the others there.

    The shortest is taken over the streams as simulated (reset time not charged), so a stream with resets
    charged is compared at the same collection time.
    """
    t = min(c["total_minutes"] for c in curves.values() if not c.get("reset_seconds"))
    at = {name: cells_at(c, t) for name, c in curves.items()}
    out = {"at_minutes": round(t, 2), "cells": at}
    if "play" in at:
        out["play_vs"] = {n: (at["play"] / v if v else None) for n, v in at.items() if n != "play"}
    return out
