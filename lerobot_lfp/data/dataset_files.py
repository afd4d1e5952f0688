"""The files of a LeRobotDataset v3.0 root, and writing them so a kill or a power cut cannot tear one.

Only the on-disk layout LeRobot documents (``meta/info.json``, ``meta/stats.json``, ``meta/tasks.parquet``,
``meta/episodes/``, ``data/``, ``videos/``) is used here, the same in LeRobot 0.4.4 and 0.6.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pyarrow as pa

INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
TASKS_PATH = "meta/tasks.parquet"
EPISODES_DIR = "meta/episodes"
# Directory names LeRobot's tempfile.mkdtemp(dir=root) produces while encoding videos.
LEROBOT_TMPDIR_RE = re.compile(r"tmp[A-Za-z0-9_]{8}")


def read_info(root: Path) -> dict | None:
    try:
        with open(root / INFO_PATH) as f:
            info = json.load(f)
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    return info if isinstance(info, dict) and "total_episodes" in info else None


def fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):  # not supported everywhere (e.g. Windows)
        fsync_file(path)


def durable_replace(src: Path, dst: Path) -> None:
    """Atomic, durable move of a complete file (fsync first so a power cut cannot reorder it)."""
    fsync_file(src)
    os.replace(src, dst)


def atomic_write_json(data: dict, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=4, ensure_ascii=False)
    durable_replace(tmp, path)


def atomic_write_parquet(table: pa.Table, path: Path) -> None:
    import pyarrow.parquet as pq

    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp, compression="snappy")
    durable_replace(tmp, path)
