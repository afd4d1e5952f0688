"""When the 18 task oracles become true along a stream: the events marked on a rerun timeline.

An oracle compares a start snapshot with the current one (`tasks.achieved_tasks`, as play counting does).
A rollout has one start (its reset); a play stream has none, so there the reference slides: the scene
`window` frames earlier. An event is the frame where a task's oracle turns from false to true.
"""

from __future__ import annotations

from collections import deque

from lerobot_lfp.envs.tasks import Snapshot, achieved_tasks


class OracleEventTracker:
    """Feed one snapshot per frame; `update` returns the tasks whose oracle just turned true."""

    def __init__(self, window: int | None = None) -> None:
        if window is not None and window < 1:
            raise ValueError(f"window must be >= 1 frame (or None for a fixed start), got {window}")
        self.window = window
        self._history: deque[Snapshot] = deque(maxlen=None if window is None else window + 1)
        self._active: set[str] = set()

    def update(self, now: Snapshot) -> list[str]:
        if self.window is None and self._history:
            reference = self._history[0]
        else:
            self._history.append(now)
            reference = self._history[0]
        holding = set(achieved_tasks(reference, now))
        new = sorted(holding - self._active)
        self._active = holding
        return new
