"""EpisodeWriter against real LeRobot 0.4.4 datasets on disk (no mocks).

The SIGKILL test runs a real child process; the other tests reproduce the leftovers a kill can leave.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")  # before huggingface_hub is imported (lazily, below)

import numpy as np
import pytest

from lerobot_lfp.data.episode_writer import STAGING_DIRNAME, EpisodeWriter

REPO_ID = "local/episode_writer_test"
FPS = 10
STATE = {"dtype": "float32", "shape": (5,), "names": [f"s{i}" for i in range(5)]}
ACTION = {"dtype": "float32", "shape": (3,), "names": ["x", "y", "grip"]}
CAMERA = {"dtype": "video", "shape": (32, 32, 3), "names": ["height", "width", "channels"]}
CAM = "observation.images.static"


def make_features(video: bool = False) -> dict:
    feats = {"observation.state": dict(STATE), "action": dict(ACTION)}
    if video:
        feats[CAM] = dict(CAMERA)
    return feats


def make_episode(i: int, video: bool = False) -> dict[str, np.ndarray]:
    """Deterministic episode i (also used by the child process of the SIGKILL test)."""
    length = 8 + (i % 3) * 3
    rng = np.random.default_rng(1000 + i)
    ep = {
        "observation.state": rng.standard_normal((length, 5)).astype(np.float32),
        "action": rng.uniform(-1, 1, (length, 3)).astype(np.float32),
    }
    if video:
        # Per-frame brightness far apart (ordering errors show) plus a gradient (not a flat image).
        base = (20 + 13 * np.arange(length) + 23 * i) % 200  # >= 13 apart within an episode
        grad = np.add.outer(np.arange(32), np.arange(32)) // 2
        img = base[:, None, None] + grad[None, :, :]
        ep[CAM] = np.repeat(img[..., None], 3, axis=-1).astype(np.uint8)
    return ep


def load(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(REPO_ID, root=root, video_backend="pyav")


def check_episodes(root: Path, expected: list[dict[str, np.ndarray]], tasks: list[list[str]]) -> None:
    """Reload with LeRobot and compare every frame, in order."""
    ds = load(root)
    assert ds.num_episodes == len(expected)
    assert ds.fps == FPS
    assert ds.num_frames == sum(len(e["action"]) for e in expected)
    idx = 0
    for ep_i, (ep, ep_tasks) in enumerate(zip(expected, tasks, strict=True)):
        length = len(ep["action"])
        decoded = []
        for t in range(length):
            item = ds[idx]
            assert int(item["episode_index"]) == ep_i
            assert int(item["frame_index"]) == t
            assert int(item["index"]) == idx
            assert item["task"] == ep_tasks[t]
            np.testing.assert_array_equal(item["observation.state"].numpy(), ep["observation.state"][t])
            np.testing.assert_array_equal(item["action"].numpy(), ep["action"][t])
            if CAM in ep:
                decoded.append(item[CAM].numpy().transpose(1, 2, 0) * 255.0)
            idx += 1
        if CAM in ep:  # lossy codec: each decoded frame is close to, and closest to, its own original
            dist = np.array([[np.abs(d - o).mean() for o in ep[CAM].astype(np.float64)] for d in decoded])
            assert dist.diagonal().max() < 6.0, dist.diagonal()
            assert (dist.argmin(axis=1) == np.arange(length)).all()


def write(root: Path, episodes: list[int], video: bool = False, **kwargs) -> list[dict[str, np.ndarray]]:
    eps = [make_episode(i, video) for i in episodes]
    with EpisodeWriter(root, REPO_ID, FPS, make_features(video), **kwargs) as writer:
        for ep in eps:
            writer.write_episode(ep, "pick the cube")
    return eps


def test_state_only_roundtrip(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    eps = [make_episode(i) for i in range(3)]
    per_frame = [f"step {t % 2}" for t in range(len(eps[1]["action"]))]
    with EpisodeWriter(root, REPO_ID, FPS, make_features()) as writer:
        writer.write_episode(eps[0], "pick the cube")
        assert (writer.num_episodes, writer.num_frames) == (1, len(eps[0]["action"]))
        writer.write_episode(eps[1], per_frame)
        # float64 input is cast to the declared float32
        writer.write_episode({k: v.astype(np.float64) for k, v in eps[2].items()}, "place")
        assert writer.num_episodes == 3
    assert not (root / STAGING_DIRNAME).exists()
    tasks = [["pick the cube"] * len(eps[0]["action"]), per_frame, ["place"] * len(eps[2]["action"])]
    check_episodes(root, eps, tasks)


def test_video_roundtrip(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    eps = write(root, [0, 1, 2], video=True)
    info = json.loads((root / "meta/info.json").read_text())
    assert info["features"][CAM]["dtype"] == "video"
    check_episodes(root, eps, [["pick the cube"] * len(e["action"]) for e in eps])


def test_existing_root_requires_resume(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    write(root, [0])
    with pytest.raises(FileExistsError) as err:
        EpisodeWriter(root, REPO_ID, FPS, make_features())
    assert str(root) in str(err.value) and "--resume" in str(err.value)
    # An existing but empty directory is not a dataset: it is used as a new root.
    empty = tmp_path / "empty"
    empty.mkdir()
    write(empty, [0])
    assert load(empty).num_episodes == 1


def test_resume_appends_and_checks_compatibility(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    first = write(root, [0, 1], video=True)
    with pytest.raises(ValueError, match="fps"):
        EpisodeWriter(root, REPO_ID, FPS + 1, make_features(True), resume=True)
    bad = make_features(True)
    bad["observation.state"] = {**STATE, "shape": (6,)}
    with pytest.raises(ValueError, match=r"observation\.state\.shape"):
        EpisodeWriter(root, REPO_ID, FPS, bad, resume=True)
    with pytest.raises(ValueError, match="features only in the dataset"):
        EpisodeWriter(root, REPO_ID, FPS, make_features(False), resume=True)

    with EpisodeWriter(root, REPO_ID, FPS, make_features(True), resume=True) as writer:
        assert writer.num_episodes == 2
        assert writer.num_frames == sum(len(e["action"]) for e in first)
        more = [make_episode(i, True) for i in (2, 3)]
        for ep in more:
            writer.write_episode(ep, "pick the cube")
    eps = first + more
    check_episodes(root, eps, [["pick the cube"] * len(e["action"]) for e in eps])
    # resume on a missing root creates it
    fresh = tmp_path / "fresh"
    write(fresh, [0], resume=True)
    assert load(fresh).num_episodes == 1


def test_failed_episode_is_discarded_and_writer_continues(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    good = [make_episode(i, True) for i in range(3)]
    with EpisodeWriter(root, REPO_ID, FPS, make_features(True)) as writer:
        writer.write_episode(good[0], "pick the cube")
        with pytest.raises(ValueError):  # caught before LeRobot is touched
            writer.write_episode({**good[1], "action": good[1]["action"][:-1]}, "pick the cube")
        bad_images = {**good[1], CAM: np.zeros((len(good[1]["action"]), 16, 16, 3), np.uint8)}
        with pytest.raises(ValueError):  # raised inside LeRobot's add_frame, mid-episode
            writer.write_episode(bad_images, "pick the cube")
        assert writer.num_episodes == 1
        writer.write_episode(good[1], "pick the cube")
        writer.write_episode(good[2], "pick the cube")
    check_episodes(root, good, [["pick the cube"] * len(e["action"]) for e in good])


def test_keyboard_interrupt_keeps_completed_episodes(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    eps = [make_episode(0)]
    with pytest.raises(KeyboardInterrupt), EpisodeWriter(root, REPO_ID, FPS, make_features()) as writer:
        writer.write_episode(eps[0], "pick the cube")
        raise KeyboardInterrupt
    assert not (root / STAGING_DIRNAME).exists()
    check_episodes(root, eps, [["pick the cube"] * len(eps[0]["action"])])
    # Interrupted before any episode: the empty dataset is removed again.
    empty = tmp_path / "never"
    with pytest.raises(KeyboardInterrupt), EpisodeWriter(empty, REPO_ID, FPS, make_features()):
        raise KeyboardInterrupt
    assert not empty.exists()


def test_resume_repairs_leftovers_of_interrupted_write(tmp_path: Path) -> None:
    """Recreate on disk what a kill during write / publish of episode 2 leaves behind."""
    src = tmp_path / "src"
    eps = [make_episode(i, True) for i in range(3)]
    snapshot: dict[str, str] = {}
    with EpisodeWriter(src, REPO_ID, FPS, make_features(True)) as writer:
        for i, ep in enumerate(eps):
            writer.write_episode(ep, "pick the cube" if i < 2 else "a new task")
            if i == 1:
                snapshot = {n: (src / "meta" / n).read_text() for n in ("info.json", "stats.json")}
    root = tmp_path / "ds"
    shutil.copytree(src, root)
    # Kill between publishing stats.json and info.json of episode 2: its files, its task and its
    # stats are on disk, info.json still says 2 episodes.
    (root / "meta/info.json").write_text(snapshot["info.json"])
    (root / STAGING_DIRNAME / "data/chunk-000").mkdir(parents=True)
    (root / STAGING_DIRNAME / "data/chunk-000/file-003.parquet").write_bytes(b"PAR1")
    assert load(root).num_episodes == 2  # still loadable: the uncommitted episode is not counted
    # What plain LeRobot leaves when killed: a footer-less parquet and its scratch dirs.
    (root / "data/chunk-000/file-007.parquet").write_bytes(b"PAR1" + b"\0" * 100)
    (root / "meta/episodes/chunk-000/file-007.parquet").write_bytes(b"PAR1")
    (root / "images" / CAM / "episode-000003").mkdir(parents=True)
    (root / "tmpabcd1234").mkdir()

    with EpisodeWriter(root, REPO_ID, FPS, make_features(True), resume=True) as writer:
        assert writer.num_episodes == 2
        assert not (root / "data/chunk-000/file-002.parquet").exists()
        assert not (root / "data/chunk-000/file-007.parquet").exists()
        assert not (root / "images").exists() and not (root / "tmpabcd1234").exists()
        stats = json.loads((root / "meta/stats.json").read_text())
        want = json.loads(snapshot["stats.json"])
        for key in ("observation.state", "action"):
            for stat in ("mean", "std", "min", "max", "count"):
                np.testing.assert_allclose(stats[key][stat], want[key][stat], rtol=1e-5, atol=1e-6)
        replacement = make_episode(5, True)
        writer.write_episode(replacement, "pick the cube")
    final = [eps[0], eps[1], replacement]
    check_episodes(root, final, [["pick the cube"] * len(e["action"]) for e in final])
    assert list(load(root).meta.tasks.index) == ["pick the cube"]


CHILD = """
import sys
sys.path[:0] = [{repo!r}, {tests!r}]
from lerobot_lfp.data.episode_writer import EpisodeWriter
from test_episode_writer import FPS, REPO_ID, make_episode, make_features

writer = EpisodeWriter({root!r}, REPO_ID, FPS, make_features(True))
for i in range(10_000):
    writer.write_episode(make_episode(i, True), "pick the cube")
    print("done", i, flush=True)
"""


def test_sigkill_keeps_completed_episodes_and_resume_continues(tmp_path: Path) -> None:
    import lerobot_lfp

    root = tmp_path / "ds"
    script = tmp_path / "child.py"
    repo = str(Path(lerobot_lfp.__path__[0]).parent)
    script.write_text(textwrap.dedent(CHILD.format(repo=repo, tests=str(Path(__file__).parent), root=str(root))))
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    proc = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env
    )
    completed = 0
    done_at: list[float] = []
    deadline = time.monotonic() + 120
    try:
        assert proc.stdout is not None
        while completed < 3 and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            if line.startswith("done"):
                completed += 1
                done_at.append(time.monotonic())
        # land inside the next episode's write: half of the last episode's time after it ended
        time.sleep(0.5 * (done_at[-1] - done_at[-2]) if len(done_at) >= 2 else 0.0)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    assert completed == 3, "child did not report 3 episodes"

    ds = load(root)  # no repair needed to read it
    n = ds.num_episodes
    assert n >= completed
    eps = [make_episode(i, True) for i in range(n)]
    check_episodes(root, eps, [["pick the cube"] * len(e["action"]) for e in eps])

    with EpisodeWriter(root, REPO_ID, FPS, make_features(True), resume=True) as writer:
        assert writer.num_episodes == n
        for i in (n, n + 1):
            eps.append(make_episode(i, True))
            writer.write_episode(eps[-1], "pick the cube")
    assert not (root / STAGING_DIRNAME).exists()
    check_episodes(root, eps, [["pick the cube"] * len(e["action"]) for e in eps])
