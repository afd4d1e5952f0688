"""`lerobot-lfp viz dataset`: one episode of a play (or demo) dataset as a rerun recording.

Cameras are decoded with PyAV, in order, for that episode only (LeRobot's `lerobot-dataset-viz` needs
torchcodec, which finds no FFmpeg here). Each frame's state rebuilds the MuJoCo scene (`state_scene`), which
feeds the 3D view and the 18 task oracles: `events/oracle` marks every frame where a task's oracle turns true
relative to the scene `window` frames earlier (`oracle_events`; play has no resets to compare against).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_lfp.envs.controller import CONTROL_HZ

EVENT_WINDOW = 3 * CONTROL_HZ  # frames: about one play behaviour


@dataclass
class EpisodeReplay:
    episode: int
    frames: int
    cameras: list[str]
    events: list[tuple[int, str]] = field(default_factory=list)  # (frame index, task)


def episode_frames(root: Path, meta, episode: int) -> tuple[np.ndarray, np.ndarray]:
    """observation.state (T, 30) and action (T, 8) of one episode, in frame order."""
    import pyarrow.parquet as pq

    ep = meta.episodes[episode]
    path = root / meta.data_path.format(chunk_index=ep["data/chunk_index"], file_index=ep["data/file_index"])
    table = pq.read_table(path, columns=["observation.state", "action", "frame_index", "episode_index"],
                          filters=[("episode_index", "=", episode)])
    order = np.argsort(table.column("frame_index").to_numpy(), kind="stable")
    state = np.stack(table.column("observation.state").to_numpy(zero_copy_only=False))[order]
    action = np.stack(table.column("action").to_numpy(zero_copy_only=False))[order]
    if len(state) != ep["length"]:
        raise ValueError(f"{path}: episode {episode} has {len(state)} rows, meta/episodes says {ep['length']}")
    return state.astype(np.float32), action.astype(np.float32)


def episode_video(root: Path, meta, episode: int, key: str) -> Iterator[np.ndarray]:
    """HxWx3 uint8 frames of camera `key` for one episode, decoded in order with PyAV."""
    import av

    ep = meta.episodes[episode]
    path = root / meta.video_path.format(video_key=key, chunk_index=ep[f"videos/{key}/chunk_index"],
                                         file_index=ep[f"videos/{key}/file_index"])
    t0, length, tol = float(ep[f"videos/{key}/from_timestamp"]), int(ep["length"]), 0.25 / meta.fps
    produced = 0
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        container.seek(int(max(t0 - 1.0, 0) / stream.time_base), stream=stream, backward=True)
        for frame in container.decode(stream):
            t = float(frame.time)
            if t < t0 + produced / meta.fps - tol:
                continue
            yield frame.to_ndarray(format="rgb24")
            produced += 1
            if produced == length:
                return
    raise ValueError(f"{path}: camera {key} has {produced} frames for episode {episode}, expected {length}")


def record_dataset_episode(root: str | Path, episode: int, rec, window: int = EVENT_WINDOW,
                           repo_id: str = "local/dataset") -> EpisodeReplay:
    """Log episode `episode` of the dataset at `root` into `rec`; returns what was logged."""
    import rerun as rr
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from lerobot_lfp.envs.scene import Scene
    from lerobot_lfp.envs.tasks import snapshot
    from lerobot_lfp.viz.oracle_events import OracleEventTracker
    from lerobot_lfp.viz.rollout_recorder import declare_series, log_action, log_images
    from lerobot_lfp.viz.scene_3d import ScenePoseLogger, log_scene_geometry
    from lerobot_lfp.viz.state_scene import set_scene_from_state

    root = Path(root)
    if not (root / "meta" / "info.json").is_file():
        raise FileNotFoundError(f"--root {root} is not a LeRobotDataset (no meta/info.json)")
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    if not 0 <= episode < meta.total_episodes:
        raise ValueError(f"--episode {episode} is out of range: the dataset at {root} has episodes "
                         f"0..{meta.total_episodes - 1}")
    state, action = episode_frames(root, meta, episode)
    cameras = [k for k in meta.video_keys]
    videos = {k.removeprefix("observation.images."): episode_video(root, meta, episode, k) for k in cameras}
    scene = Scene()
    log_scene_geometry(rec, scene)
    declare_series(rec)
    poses = ScenePoseLogger(scene)
    tracker = OracleEventTracker(window=window)
    task = meta.episodes[episode]["tasks"]
    rec.log("events/episode", rr.TextLog(f"episode {episode} of {root}: {len(state)} frames, tasks {task}"),
            static=True)
    out = EpisodeReplay(episode=episode, frames=len(state), cameras=list(videos))
    for t in range(len(state)):
        rec.set_time("frame", sequence=t)
        rec.set_time("time", duration=t / meta.fps)
        set_scene_from_state(scene, state[t])
        log_images(rec, "camera", {name: next(frames) for name, frames in videos.items()})
        poses.log(rec, state[t])
        log_action(rec, action[t])
        for name in tracker.update(snapshot(scene)):
            rec.log("events/oracle", rr.TextLog(f"oracle: {name}", level="INFO"))
            out.events.append((t, name))
    return out
