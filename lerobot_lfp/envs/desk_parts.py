"""Which parts of the desk a change of observation.state touches, and which part each task is about.

A chain's goals are meant to be one task done each, as a single-task case's goal is (`envs.chains`): a goal whose
change from the state it was given in touches another part as well has side effects.
"""

from __future__ import annotations

import numpy as np

from lerobot_lfp.envs.scene import STATE_INDEX
from lerobot_lfp.envs.tasks import TASKS

PART_MOVED = 0.01  # m for the block, door and drawer; 1 - |q.q'| for the block's orientation (about 16 degrees)
BLOCK_POS = [STATE_INDEX[n] for n in ("block_x", "block_y", "block_z")]
BLOCK_QUAT = [STATE_INDEX[n] for n in ("block_qw", "block_qx", "block_qy", "block_qz")]


def changed_parts(before: np.ndarray, after: np.ndarray) -> set[str]:
    """The parts of the desk ("block", "door", "drawer", "light_<colour>") that differ between two observation
    states."""
    out = set()
    if (np.linalg.norm(after[BLOCK_POS] - before[BLOCK_POS]) > PART_MOVED
            or 1 - abs(float(after[BLOCK_QUAT] @ before[BLOCK_QUAT])) > PART_MOVED):
        out.add("block")
    out |= {p for p in ("door", "drawer") if abs(after[STATE_INDEX[p]] - before[STATE_INDEX[p]]) > PART_MOVED}
    out |= {f"light_{c}" for c in ("red", "green", "blue")
            if abs(after[STATE_INDEX[f"light_{c}"]] - before[STATE_INDEX[f"light_{c}"]]) > 0.5}
    return out


def task_part(task: str) -> str:
    """The part of the desk a task is about (its oracle's)."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; expected one of {list(TASKS)}")
    if task.startswith("push_"):
        return f"light_{task.split('_')[1]}"
    if task.endswith("drawer"):
        return "drawer"
    if task.endswith("sliding"):
        return "door"
    return "block"


def side_effects(before: np.ndarray, after: np.ndarray, task: str) -> set[str]:
    """The parts a subtask's goal changes besides its own."""
    return changed_parts(before, after) - {task_part(task)}
