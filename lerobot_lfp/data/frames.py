"""observation.state, action and task_index of every frame of a LeRobot v3.0 dataset, read once with pyarrow."""

from __future__ import annotations

from pathlib import Path

import numpy as np

STATE_KEY = "observation.state"
ACTION_KEY = "action"


def read_frames(root: Path, meta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """state (N, S), action (N, A) float32 and task_index (N,) int64 of every frame, in global index order."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    eps = meta.episodes  # the files the metadata references (not whatever else lies under data/)
    pairs = sorted(set(zip(eps["data/chunk_index"], eps["data/file_index"], strict=True)))
    files = [root / meta.data_path.format(chunk_index=c, file_index=f) for c, f in pairs]
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        raise FileNotFoundError(f"dataset at {root}: data files listed in meta/episodes are missing: {missing[:3]}")
    cols = [STATE_KEY, ACTION_KEY, "index", "task_index"]
    table = pa.concat_tables([pq.read_table(f, columns=cols) for f in files])

    def matrix(tab, col: str) -> np.ndarray:
        dim = int(np.prod(meta.features[col]["shape"]))
        flat = tab.column(col).combine_chunks().flatten().to_numpy(zero_copy_only=False)
        return flat.astype(np.float32).reshape(-1, dim)  # a writable copy

    index = table.column("index").to_numpy()
    n = meta.total_frames
    order = np.argsort(index, kind="stable")
    if len(index) != n or not np.array_equal(index[order], np.arange(n)):
        raise ValueError(
            f"dataset at {root}: the parquet files hold {len(index)} rows whose 'index' is not 0..{n - 1} "
            f"(meta says {n} frames); is a collection still running or was it interrupted?"
        )
    state, action = matrix(table, STATE_KEY), matrix(table, ACTION_KEY)
    task = table.column("task_index").to_numpy().astype(np.int64)
    if not np.array_equal(order, np.arange(n)):
        state, action, task = state[order], action[order], task[order]
    del table
    pa.default_memory_pool().release_unused()  # else Arrow's allocator keeps the table's pages (~3x the data)
    return np.ascontiguousarray(state), np.ascontiguousarray(action), task
