"""InMemoryWindows: hindsight-goal windows from real play datasets (made by `lerobot-lfp collect`),
checked frame by frame against LeRobotDataset's own windows, and statistically against the uniform
draw the sampler promises (fixed seeds: deterministic, yet a broken sampler fails by a wide margin)."""

from __future__ import annotations

import json
import math
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from lerobot_lfp.data.windows import InMemoryWindows

STATE, ACTION = "observation.state", "action"
CAMS = ["observation.images.static", "observation.images.gripper"]
# `--minutes 1 --episode-minutes 0.3`: episodes of 540, 540, 540 and 180 frames (unequal on purpose, so
# that "episode chosen in proportion to its valid starts" differs from "episode chosen uniformly").
LENGTHS = [540, 540, 540, 180]


@pytest.fixture(scope="session")
def ds(play_root) -> InMemoryWindows:
    return InMemoryWindows.from_lerobot("test/play", play_root, seed=7)


@pytest.fixture(scope="session")
def lerobot_windows(play_root):
    """LeRobot's own loader of the same windows: kappa_high frames from each index, clamped and padded."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    fps = 30
    deltas = [i / fps for i in range(32)]
    return LeRobotDataset("test/play", root=play_root, video_backend="pyav",
                          delta_timestamps={STATE: deltas, ACTION: deltas})


def _chi2_critical(df: int, z: float = 4.75) -> float:
    """Wilson-Hilferty approximation of the chi-square quantile; z = 4.75 is a one-sided p of 1e-6."""
    return df * (1 - 2 / (9 * df) + z * math.sqrt(2 / (9 * df))) ** 3


def _chi2(counts: np.ndarray, expected: np.ndarray) -> float:
    return float(((counts - expected) ** 2 / expected).sum())


def _ks_uniform(u: np.ndarray) -> tuple[float, float]:
    """Kolmogorov-Smirnov distance of u to U[0, 1) and its critical value at p = 1e-6."""
    u = np.sort(u)
    n = len(u)
    d = max(np.max(np.arange(1, n + 1) / n - u), np.max(u - np.arange(n) / n))
    return float(d), math.sqrt(-0.5 * math.log(1e-6 / 2) / n)


def _check_against_source(batch: dict, lr, lengths: list[int], kappa_high: int = 32) -> None:
    """Every window lies in one episode and equals LeRobot's frames for the same global indices."""
    from_index = np.concatenate([[0], np.cumsum(lengths)])
    for j in range(len(batch["window_length"])):
        k, ep = int(batch["window_length"][j]), int(batch["episode_index"][j])
        start, first = int(batch["frame_index"][j]), int(batch["index"][j])
        assert 16 <= k <= kappa_high
        assert first == from_index[ep] + start
        assert 0 <= start and start + k <= lengths[ep], "window crosses its episode's end"
        ref = lr[first]
        assert int(ref["episode_index"]) == ep and int(ref["frame_index"]) == start
        assert not ref[f"{STATE}_is_pad"][:k].any()  # LeRobot agrees all kappa frames are in the episode
        for key in (STATE, ACTION):
            assert torch.equal(batch[key][j, :k], ref[key][:k])
            # padded steps repeat the goal frame (kappa - 1) and are flagged
            assert torch.equal(batch[key][j, k:], ref[key][k - 1].expand(kappa_high - k, -1))
            pad = batch[f"{key}_is_pad"][j]
            assert not pad[:k].any() and pad[k:].all()


def test_meta_attributes(ds, play_root):
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    meta = LeRobotDatasetMetadata("test/play", root=play_root)
    assert ds.num_frames == len(ds) == 1800 and ds.num_episodes == 4 and ds.fps == 30
    assert ds.episode_length.tolist() == LENGTHS
    assert ds.features == meta.features and set(ds.stats) >= {STATE, ACTION}
    np.testing.assert_array_equal(ds.stats[STATE]["mean"], meta.stats[STATE]["mean"])
    assert ds.state.shape == (1800, 30) and ds.action.shape == (1800, 8) and ds.state.dtype == torch.float32
    assert ds.nbytes()["ram"] == 1800 * (30 + 8) * 4 + 1800 * 8 and ds.nbytes()["memmap"] == 0


def test_items_match_lerobot_and_stay_in_episode(ds, lerobot_windows):
    items = [ds[i] for i in range(0, 1800, 9)]  # 200 items
    batch = {k: (torch.stack([it[k] for it in items]) if k != "task" else [it[k] for it in items]) for k in items[0]}
    assert batch[STATE].shape == (200, 32, 30) and batch[ACTION].shape == (200, 32, 8)
    assert batch["window_length"].dtype == torch.int64 and items[0]["window_length"].shape == ()
    assert items[0][f"{STATE}_is_pad"].dtype == torch.bool and items[0]["task"] == "play"
    _check_against_source(batch, lerobot_windows, LENGTHS)


def test_sample_batch_matches_lerobot_and_stays_in_episode(ds, lerobot_windows):
    g = torch.Generator().manual_seed(0)
    batch = ds.sample_batch(150, g)
    assert batch[STATE].shape == (150, 32, 30) and batch[ACTION].shape == (150, 32, 8)
    assert batch[f"{ACTION}_is_pad"].shape == (150, 32) and batch["window_length"].shape == (150,)
    assert batch["task"] == ["play"] * 150
    _check_against_source(batch, lerobot_windows, LENGTHS)


def test_every_window_of_an_epoch_inside_its_episode(ds):
    b = ds.get_batch(np.arange(len(ds)))
    ends = torch.tensor(LENGTHS)[b["episode_index"]]
    assert (b["frame_index"] >= 0).all() and (b["frame_index"] + b["window_length"] <= ends).all()
    big = ds.sample_batch(100_000, torch.Generator().manual_seed(3))
    ends = torch.tensor(LENGTHS)[big["episode_index"]]
    assert (big["frame_index"] + big["window_length"] <= ends).all()


@pytest.mark.parametrize("how", ["sample_batch", "items"])
def test_kappa_and_start_are_uniform(ds, how):
    """kappa ~ U{16..32}; (episode, start) uniform over all valid pairs for that kappa."""
    if how == "sample_batch":
        b = ds.sample_batch(200_000, torch.Generator().manual_seed(11))
    else:  # __getitem__'s hash-based draw, over many epochs
        parts = []
        for epoch in range(40):
            ds.set_epoch(epoch)
            parts.append(ds.get_batch(np.arange(len(ds)), with_images=False))
        ds.set_epoch(0)
        b = {k: torch.cat([p[k] for p in parts]) for k in ("window_length", "episode_index", "frame_index")}
    kappa, ep, start = (b[k].numpy() for k in ("window_length", "episode_index", "frame_index"))
    n = len(kappa)

    counts = np.bincount(kappa - 16, minlength=17)
    assert counts.shape == (17,) and counts.min() > 0, "every kappa in 16..32 must occur"
    assert _chi2(counts, np.full(17, n / 17)) < _chi2_critical(16)

    lengths = np.array(LENGTHS)
    valid = lengths[ep] - kappa + 1  # valid starts in the chosen episode for the chosen kappa
    # episodes in proportion to their valid starts (the 180-frame one gets ~8%, not 25%)
    expected = np.zeros(4)
    for k in range(16, 33):
        m = np.sum(kappa == k)
        w = lengths - k + 1
        expected += m * w / w.sum()
    ep_counts = np.bincount(ep, minlength=4)
    assert _chi2(ep_counts, expected) < _chi2_critical(3)
    # rank of the pair among all valid pairs for that kappa is uniform (KS), and so is the start within
    # its episode (chi-square over 10 bins of the valid range)
    before = np.array([np.concatenate([[0], np.cumsum(lengths - k + 1)])[:-1] for k in range(33)])
    rank = before[kappa, ep] + start
    total = np.array([np.sum(lengths - k + 1) for k in range(33)])[kappa]
    d, crit = _ks_uniform((rank + 0.5) / total)
    assert d < crit, f"KS distance {d:.4f} >= {crit:.4f}"
    rel_bins = start * 10 // valid
    expected = np.zeros(10)
    for v, m in zip(*np.unique(valid, return_counts=True), strict=True):  # exact: v need not divide by 10
        expected += m * np.bincount(np.arange(v) * 10 // v, minlength=10) / v
    assert _chi2(np.bincount(rel_bins, minlength=10), expected) < _chi2_critical(9)


def test_broken_samplers_fail_the_statistics():
    """The bounds above are tight enough: samplers that are wrong in the usual ways fail them."""
    rng = np.random.default_rng(0)
    n, lengths = 100_000, np.array(LENGTHS)
    kappa = rng.integers(16, 33, n)
    always_high = np.full(n, 32)
    assert _chi2(np.bincount(always_high - 16, minlength=17), np.full(17, n / 17)) > _chi2_critical(16)
    # episodes uniformly (not by valid starts)
    ep = rng.integers(0, 4, n)
    expected = np.zeros(4)
    for k in range(16, 33):
        w = lengths - k + 1
        expected += np.sum(kappa == k) * w / w.sum()
    assert _chi2(np.bincount(ep, minlength=4), expected) > _chi2_critical(3)
    # starts only where a kappa_high window would fit (a common shortcut): KS catches the missing tail
    ep = rng.choice(4, n, p=(lengths - 31) / np.sum(lengths - 31))
    start = (rng.random(n) * (lengths[ep] - 31)).astype(int)
    before = np.array([np.concatenate([[0], np.cumsum(lengths - k + 1)])[:-1] for k in range(33)])
    total = np.array([np.sum(lengths - k + 1) for k in range(33)])[kappa]
    d, crit = _ks_uniform((before[kappa, ep] + start + 0.5) / total)
    assert d > crit
    # always start 0
    rel = np.zeros(n, dtype=int)
    assert _chi2(np.bincount(rel, minlength=10), np.full(10, n / 10)) > _chi2_critical(9)


def test_determinism(play_root, ds):
    again = InMemoryWindows.from_lerobot("test/play", play_root, seed=7)
    other = InMemoryWindows.from_lerobot("test/play", play_root, seed=8)
    idx = np.arange(0, 1800, 7)
    a, b, c = ds.get_batch(idx), again.get_batch(idx), other.get_batch(idx)
    for key in (STATE, ACTION, "window_length", "index", f"{STATE}_is_pad"):
        assert torch.equal(a[key], b[key])
    assert not torch.equal(a["index"], c["index"])
    # the vectorised get_batch and one-at-a-time __getitem__ give the same windows
    for j, i in enumerate(idx[:50]):
        item = ds[int(i)]
        for key in (STATE, ACTION, "window_length", "frame_index", "episode_index", "index", f"{ACTION}_is_pad"):
            assert torch.equal(item[key], a[key][j]), key
    assert torch.equal(ds[-1][STATE], ds[len(ds) - 1][STATE])
    # a new epoch draws new windows, returning to the epoch gives the old ones back
    ds.set_epoch(1)
    try:
        assert not torch.equal(ds.get_batch(idx)["index"], a["index"])
    finally:
        ds.set_epoch(0)
    assert torch.equal(ds.get_batch(idx)["index"], a["index"])
    # sample_batch: same generator seed, same batch
    s1 = ds.sample_batch(64, torch.Generator().manual_seed(5))
    s2 = again.sample_batch(64, torch.Generator().manual_seed(5))
    assert torch.equal(s1[STATE], s2[STATE]) and torch.equal(s1["window_length"], s2["window_length"])
    with pytest.raises(IndexError):
        ds[len(ds)]


def test_dataloader_workers_see_the_same_windows(ds):
    from torch.utils.data import DataLoader

    sub = torch.utils.data.Subset(ds, list(range(0, 1800, 10)))
    one = next(iter(DataLoader(sub, batch_size=180, num_workers=0)))
    two = torch.cat([b["index"] for b in DataLoader(sub, batch_size=45, num_workers=2)])
    assert torch.equal(one["index"], two)
    assert one[STATE].shape == (180, 32, 30) and one["task"] == ["play"] * 180


def test_episode_subset_and_short_episodes(play_root):
    sub = InMemoryWindows.from_lerobot("test/play", play_root, episodes=[1, 3])
    assert sub.num_episodes == 2 and len(sub) == 720
    b = sub.sample_batch(5000, torch.Generator().manual_seed(0))
    assert set(b["episode_index"].unique().tolist()) == {1, 3}
    first = torch.tensor([0, 540, 1080, 1620])[b["episode_index"]]
    assert torch.equal(b["index"], first + b["frame_index"])
    # kappa_high longer than some episodes: those never host a window, kappa stops at the longest
    long = InMemoryWindows.from_lerobot("test/play", play_root, kappa_low=200, kappa_high=600)
    b = long.sample_batch(3000, torch.Generator().manual_seed(0))
    assert b[STATE].shape == (3000, 600, 30)
    assert b["window_length"].max() <= 540 and b["window_length"].min() >= 200
    assert (b["frame_index"] + b["window_length"] <= torch.tensor(LENGTHS)[b["episode_index"]]).all()
    assert 3 not in b["episode_index"].tolist()  # 180 frames < kappa_low


def test_bad_inputs(play_root, image_root, tmp_path):
    with pytest.raises(ValueError, match=r"kappa_low \(40\) must be <= kappa_high \(32\)"):
        InMemoryWindows.from_lerobot("test/play", play_root, kappa_low=40, kappa_high=32)
    with pytest.raises(ValueError, match="kappa_low must be >= 2.*got 1"):
        InMemoryWindows.from_lerobot("test/play", play_root, kappa_low=1)
    with pytest.raises(ValueError, match="kappa_low must be an integer"):
        InMemoryWindows.from_lerobot("test/play", play_root, kappa_low=16.5)
    with pytest.raises(ValueError, match="every episode is shorter than kappa_low=600: the longest has 540"):
        InMemoryWindows.from_lerobot("test/play", play_root, kappa_low=600, kappa_high=700)
    with pytest.raises(ValueError, match=r"image key 'wrist'.*available: \[.*static.*gripper"):
        InMemoryWindows.from_lerobot("test/img", image_root, image_keys=["wrist"])
    with pytest.raises(ValueError, match=r"image key 'static'.*available: \[\]"):
        InMemoryWindows.from_lerobot("test/play", play_root, image_keys=["static"])
    with pytest.raises(ValueError, match=r"episodes \[9\] not in the dataset"):
        InMemoryWindows.from_lerobot("test/play", play_root, episodes=[0, 9])
    with pytest.raises(FileNotFoundError, match="no LeRobot dataset"):
        InMemoryWindows.from_lerobot("test/none", tmp_path / "nothing")
    no_action = tmp_path / "no_action"
    shutil.copytree(play_root, no_action)
    info = json.loads((no_action / "meta" / "info.json").read_text())
    del info["features"]["action"]
    (no_action / "meta" / "info.json").write_text(json.dumps(info))
    with pytest.raises(ValueError, match="has no 'action' feature; it has: .*observation.state"):
        InMemoryWindows.from_lerobot("test/no_action", no_action)
    ds = InMemoryWindows.from_lerobot("test/play", play_root)
    with pytest.raises(ValueError, match="batch_size must be >= 1"):
        ds.sample_batch(0)
    with pytest.raises(ValueError, match="image_dtype must be"):
        ds.sample_batch(2, image_dtype=torch.bfloat16)


def _lerobot_frames(root: Path, repo_id: str, n: int) -> dict[str, torch.Tensor]:
    """Every frame of every camera as LeRobot decodes it (30-frame windows, to decode each GOP once)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    lr = LeRobotDataset(repo_id, root=root, video_backend="pyav",
                        delta_timestamps={cam: [i / 30 for i in range(30)] for cam in CAMS})
    out = {cam: [None] * n for cam in CAMS}
    for start in range(0, n, 30):
        item = lr[start]
        for cam in CAMS:
            for t in range(30):
                if start + t < n and not item[f"{cam}_is_pad"][t]:
                    out[cam][start + t] = item[cam][t]
    return {cam: torch.stack(v) for cam, v in out.items()}


def test_image_cache_equals_lerobot_decoding(image_root, tmp_path):
    cache = tmp_path / "cache"
    ds = InMemoryWindows.from_lerobot("test/img", image_root, image_keys=["static", "observation.images.gripper"],
                                      cache_dir=cache, kappa_low=8, kappa_high=12)
    assert ds.image_keys == CAMS and len(ds) == 360
    ref = _lerobot_frames(image_root, "test/img", 360)
    for cam in CAMS:
        arr = ds.images[cam]
        assert isinstance(arr, np.memmap) and arr.shape == (360, 32, 32, 3) and arr.dtype == np.uint8
        mine = torch.from_numpy(np.array(arr)).permute(0, 3, 1, 2).float() / 255
        assert torch.equal(mine, ref[cam])  # the same AV1 stream through the same PyAV: bit-identical
    assert ds.nbytes()["memmap"] == 2 * 360 * 32 * 32 * 3

    # items and batches: (T, 3, H, W) float32 in [0, 1], real frames then the goal repeated
    for i in (0, 100, 359):
        item = ds[i]
        k, first = int(item["window_length"]), int(item["index"])
        for cam in CAMS:
            x = item[cam]
            assert x.shape == (12, 3, 32, 32) and x.dtype == torch.float32
            assert torch.equal(x[:k], ref[cam][first : first + k])
            assert torch.equal(x[k:], ref[cam][first + k - 1].expand(12 - k, -1, -1, -1))
            assert not item[f"{cam}_is_pad"][:k].any() and item[f"{cam}_is_pad"][k:].all()
    b = ds.sample_batch(16, torch.Generator().manual_seed(0))
    b8 = ds.sample_batch(16, torch.Generator().manual_seed(0), image_dtype=torch.uint8)
    for cam in CAMS:
        assert b[cam].shape == (16, 12, 3, 32, 32) and b8[cam].dtype == torch.uint8
        assert torch.equal(b8[cam].float() / 255, b[cam])
        for j in range(16):
            k, first = int(b["window_length"][j]), int(b["index"][j])
            assert torch.equal(b[cam][j, :k], ref[cam][first : first + k])
    assert "observation.images.static" not in ds.sample_batch(4, with_images=False)
    # out=: the previous batch's camera tensors are refilled in place, with the same values as a fresh batch
    reused = ds.sample_batch(16, torch.Generator().manual_seed(0), out=ds.sample_batch(16))
    for cam in CAMS:
        assert torch.equal(reused[cam], b[cam])
    again = ds.sample_batch(16, torch.Generator().manual_seed(1), out=reused)
    assert again[CAMS[0]].data_ptr() == reused[CAMS[0]].data_ptr()
    assert ds.sample_batch(8, out=again)[CAMS[0]].shape[0] == 8  # other size: a new tensor
    # spawn-started DataLoader workers get a pickled copy: the memmaps are reopened, not copied
    blob = pickle.dumps(ds)
    assert len(blob) < 1_000_000
    assert torch.equal(pickle.loads(blob)[100][CAMS[1]], ds[100][CAMS[1]])

    # reused while valid; rebuilt when incomplete (no sidecar) or when the videos changed
    npy = cache / "observation.images.static.npy"
    side = cache / "observation.images.static.json"
    stamp = npy.stat().st_mtime_ns
    again = InMemoryWindows.from_lerobot("test/img", image_root, image_keys=["static"], cache_dir=cache)
    assert npy.stat().st_mtime_ns == stamp and np.array_equal(again.images[CAMS[0]], ds.images[CAMS[0]])
    assert not list(cache.glob("*.tmp*"))
    side.unlink()
    InMemoryWindows.from_lerobot("test/img", image_root, image_keys=["static"], cache_dir=cache)
    assert side.is_file() and npy.stat().st_mtime_ns != stamp
    meta = json.loads(side.read_text())
    meta["files"][0][1] += 1  # as if a video file had been rewritten
    side.write_text(json.dumps(meta))
    stamp = npy.stat().st_mtime_ns
    rebuilt = InMemoryWindows.from_lerobot("test/img", image_root, image_keys=["static"], cache_dir=cache)
    assert npy.stat().st_mtime_ns != stamp and np.array_equal(rebuilt.images[CAMS[0]], ds.images[CAMS[0]])
    # the default cache lives outside the dataset root, in the root's own folder under the cache home
    from lerobot_lfp.data.cache_home import cache_entries, cache_home, clear_cache, dataset_cache_dir

    InMemoryWindows.from_lerobot("test/img", image_root, image_keys=["gripper"])
    folder = dataset_cache_dir(image_root)
    assert (folder / "observation.images.gripper.npy").is_file() and cache_home() in folder.parents
    assert not [p for p in image_root.rglob("*") if ".lfp_cache" in p.parts or p.suffix == ".npy"]
    mine = [e for e in cache_entries() if e.root == str(image_root.resolve())]
    assert len(mine) == 1 and mine[0].bytes >= 360 * 32 * 32 * 3
    assert clear_cache(image_root) == mine and not folder.exists()


def test_lerobot_layout_several_episodes_per_file(tmp_path):
    """LeRobot's own writer packs episodes into one parquet and one mp4 (from_timestamp > 0), with tasks."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path / "lr"
    features = {
        STATE: {"dtype": "float32", "shape": (30,), "names": None},
        ACTION: {"dtype": "float32", "shape": (8,), "names": None},
        "observation.images.cam": {"dtype": "video", "shape": (32, 32, 3), "names": ["height", "width", "channels"]},
    }
    w = LeRobotDataset.create("test/lr", fps=30, features=features, root=root, use_videos=True)
    rng = np.random.default_rng(0)
    lengths = [40, 25, 50]
    for e, n in enumerate(lengths):
        for t in range(n):
            img = np.full((32, 32, 3), (e * 80 + t * 3) % 256, np.uint8)
            img[:, : t % 32] = 255
            w.add_frame({STATE: rng.standard_normal(30).astype(np.float32),
                         ACTION: rng.standard_normal(8).astype(np.float32),
                         "observation.images.cam": img, "task": f"task{e % 2}"})
        w.save_episode()
    w.finalize()
    assert len(list((root / "videos").rglob("*.mp4"))) == 1

    ds = InMemoryWindows.from_lerobot("test/lr", root, image_keys=["cam"], kappa_low=4, kappa_high=8)
    lr = LeRobotDataset("test/lr", root=root, video_backend="pyav")
    assert ds.episode_length.tolist() == lengths
    for gi in (0, 39, 40, 64, 65, 114):
        ref = lr[gi]
        assert torch.equal(ds.state[gi], ref[STATE]) and torch.equal(ds.action[gi], ref[ACTION])
        mine = torch.from_numpy(np.array(ds.images["observation.images.cam"][gi])).permute(2, 0, 1).float() / 255
        assert torch.equal(mine, ref["observation.images.cam"])
    b = ds.get_batch(np.arange(len(ds)))
    tasks = {0: "task0", 1: "task1", 2: "task0"}
    assert b["task"] == [tasks[int(e)] for e in b["episode_index"]]
    assert (b["frame_index"] + b["window_length"] <= torch.tensor(lengths)[b["episode_index"]]).all()


def test_cache_command_lists_and_clears(image_root, bin_dir, subprocess_env):
    """`lerobot-lfp cache`: the derived caches with their dataset roots and sizes; `--clear` removes them."""
    import subprocess

    InMemoryWindows.from_lerobot("test/img", image_root, image_keys=["static"])

    def cache(*args: str) -> str:
        proc = subprocess.run([str(bin_dir / "lerobot-lfp"), "cache", *args], capture_output=True, text=True,
                              env=subprocess_env, timeout=120)
        assert proc.returncode == 0, proc.stderr[-2000:]
        return proc.stdout

    listed = cache()
    assert str(image_root.resolve()) in listed and "MiB" in listed
    assert "removed 1 cache folder(s)" in cache("--clear", "--root", str(image_root))
    assert str(image_root.resolve()) not in cache()
