"""Bring a dataset root back to its committed episodes after an interrupted write (`EpisodeWriter(resume=True)`).

``info.json``'s ``total_episodes`` is the commit point (see ``episode_writer``): every data, video or
episodes-metadata file or row beyond it is a leftover of a killed write. Repair deletes those, drops tasks that only
a discarded episode brought, and recomputes ``stats.json`` from the per-episode stats when anything was discarded.
It works on the files alone (``dataset_files``), not on LeRobot's objects.
"""

from __future__ import annotations

import logging
import shutil
from pathlib import Path
from typing import Any

from lerobot_lfp.data.dataset_files import (
    EPISODES_DIR,
    INFO_PATH,
    LEROBOT_TMPDIR_RE,
    STATS_PATH,
    TASKS_PATH,
    atomic_write_json,
    atomic_write_parquet,
    durable_replace,
)

logger = logging.getLogger("lerobot_lfp.data.episode_writer")


def repair_dataset(root: Path, info: dict) -> None:
    """Delete everything in `root` that belongs to no committed episode (`info`'s total_episodes); keep the
    metadata consistent with what is left. Raises RuntimeError where committed files are missing or damaged."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    removed: list[str] = []
    for scratch in [root / "images", *(p for p in root.iterdir() if LEROBOT_TMPDIR_RE.fullmatch(p.name))]:
        if scratch.is_dir():
            shutil.rmtree(scratch, ignore_errors=True)
            removed.append(scratch.name + "/")
    n = int(info["total_episodes"])

    rows: list[dict[str, Any]] = []
    for path in sorted((root / EPISODES_DIR).glob("*/*.parquet")):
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
            atomic_write_parquet(table, path)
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
            atomic_write_parquet(table.filter(pa.array(mask)), path)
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

    if prune_tasks(root, info):  # tasks.parquet is published first: it may hold a discarded task
        removed.append("tasks of uncommitted episodes")
    if removed:
        logger.warning("Repaired %s: discarded leftovers of an interrupted write: %s", root, removed)
    if any(not r.endswith("/") for r in removed):
        # The discarded episode may already be in stats.json (published just before info.json).
        recompute_stats(root, n)

    total_frames = sum(int(r["length"]) for r in rows)
    if int(info["total_frames"]) != total_frames:
        info["total_frames"] = total_frames
        atomic_write_json(info, root / INFO_PATH)

def prune_tasks(root: Path, info: dict) -> bool:
    """Drop tasks beyond info's total_tasks (new tasks are appended, so committed indices stay)."""
    import pandas as pd

    path = root / TASKS_PATH
    if not path.exists():
        return False
    tasks = pd.read_parquet(path)
    keep = tasks["task_index"] < int(info["total_tasks"])
    if keep.all():
        return False
    tmp = path.with_name(path.name + ".tmp")
    tasks[keep].to_parquet(tmp)
    durable_replace(tmp, path)
    return True


def recompute_stats(root: Path, num_episodes: int) -> None:
    """stats.json = aggregate of the per-episode stats LeRobot stores in meta/episodes."""
    import numpy as np
    import pyarrow.parquet as pq
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.utils import serialize_dict, unflatten_dict

    per_episode = []
    for path in sorted((root / EPISODES_DIR).glob("*/*.parquet")):
        table = pq.read_table(path)
        cols = [c for c in table.column_names if c.startswith("stats/")]
        for row in table.select(["episode_index", *cols]).to_pylist():
            if int(row.pop("episode_index")) < num_episodes:
                flat = {k.removeprefix("stats/"): np.asarray(v) for k, v in row.items() if v is not None}
                per_episode.append(unflatten_dict(flat))
    if per_episode:
        atomic_write_json(serialize_dict(aggregate_stats(per_episode)), root / STATS_PATH)
