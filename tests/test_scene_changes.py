"""Scene-change-bounded windows: the horizons on a hand-made stream, and the sampler on a real play dataset
(every window ends no later than the first scene change that ends kappa_low frames after its start)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lerobot_lfp.data.scene_changes import (
    change_ends,
    moving_frames,
    object_thresholds,
    scene_change_horizons,
)
from lerobot_lfp.data.windows import InMemoryWindows
from lerobot_lfp.envs.scene import STATE_INDEX, STATE_NAMES

STATE_KEY = "observation.state"
COLUMNS, THRESHOLDS = object_thresholds(STATE_NAMES)


def stream(n: int = 300) -> np.ndarray:
    """A still scene in which the block slides 5 cm over frames 50..69 and the red light toggles at frame 150."""
    s = np.zeros((n, len(STATE_NAMES)), dtype=np.float32)
    s[:, STATE_INDEX["block_qw"]] = 1.0
    x = STATE_INDEX["block_x"]
    s[50:70, x] = np.linspace(0.0025, 0.05, 20)
    s[70:, x] = 0.05
    s[150:, STATE_INDEX["light_red"]] = 1.0
    s[:, 0] = np.linspace(0.2, 0.6, n)  # the hand moves all the time: not a scene change
    return s


def test_changes_and_horizons_of_a_hand_made_stream():
    s = stream()
    moving = moving_frames(s, COLUMNS, THRESHOLDS)
    assert np.flatnonzero(moving).tolist() == [*range(49, 69), 149]
    assert change_ends(moving, gap=10).tolist() == [69, 150]
    h = scene_change_horizons(s, [0], [300], COLUMNS, THRESHOLDS, low=16, cap=200)
    assert h[0] == 69 and h[53] == 16 and h[54] == 150 - 54  # 69 - 54 = 15 < 16: the next change
    assert h[134] == 16 and h[135] == 200  # nothing ends 16 frames after 135: the cap
    capped = scene_change_horizons(s, [0], [300], COLUMNS, THRESHOLDS, low=16, cap=40)
    assert capped[0] == 40 and capped[54] == 40 and capped[120] == 30
    # two episodes are independent: the second starts at frame 300 of the stacked stream
    two = scene_change_horizons(np.concatenate([s, s]), [0, 300], [300, 600], COLUMNS, THRESHOLDS, 16, 200)
    assert np.array_equal(two[:300], h) and np.array_equal(two[300:], h)


def test_small_motions_and_merged_pauses():
    s = stream()
    s[200:, STATE_INDEX["block_y"]] += np.arange(100) * 5e-4  # creeping 0.5 mm a frame: not moving
    assert not moving_frames(s[200:], COLUMNS, THRESHOLDS).any()
    moving = np.zeros(100, dtype=bool)
    moving[[10, 11, 18, 40]] = True
    assert change_ends(moving, gap=10).tolist() == [19, 41]  # 11 -> 18 is a pause inside one change
    assert change_ends(moving, gap=5).tolist() == [12, 19, 41]


def test_bad_inputs():
    with pytest.raises(ValueError, match="missing \\['block_x'"):
        object_thresholds([n for n in STATE_NAMES if n != "block_x"])
    with pytest.raises(ValueError, match="low <= cap"):
        scene_change_horizons(stream(), [0], [300], COLUMNS, THRESHOLDS, low=50, cap=20)
    with pytest.raises(ValueError, match="one cap per frame"):
        InMemoryWindows(state=stream(), action=np.zeros((300, 8)), episode_from=[0], episode_to=[300],
                        max_kappa=np.full(10, 32))


def test_sampler_bounds_every_window(play_root):
    ds = InMemoryWindows.from_lerobot("test/play", play_root, kappa_low=17, kappa_high=200, seed=3,
                                      window_sampling="scene_change")
    assert "bounded by scene changes" in repr(ds)
    state = ds.state.numpy()
    cap = scene_change_horizons(state, ds.episode_from.numpy(), ds.episode_to.numpy(), COLUMNS, THRESHOLDS,
                                17, 200)
    for batch in (ds.sample_batch(4000, torch.Generator().manual_seed(0)), ds.get_batch(np.arange(len(ds)))):
        kappa, first = batch["window_length"], batch["index"]
        ep_len = (ds.episode_to - ds.episode_from)[batch["episode_index"]]
        assert (kappa >= 17).all() and (batch["frame_index"] + kappa <= ep_len).all()
        assert (kappa <= torch.from_numpy(cap)[first]).all()
        assert batch[STATE_KEY].shape[1] == 200
        # kappa is uniform below each window's cap: the mean of kappa - 17 over span is near 1/2
        span = torch.minimum(torch.from_numpy(cap)[first], ep_len - batch["frame_index"]) - 17 + 1
        u = (kappa - 17 + 0.5) / span
        assert abs(float(u.mean()) - 0.5) < 0.03
    assert cap.min() >= 17 and np.median(cap) < 200  # play has scene changes to bound windows by
    item = ds[5]
    assert item["window_length"] == ds.get_batch([5])["window_length"][0]  # one item = the same draw
    uniform = InMemoryWindows.from_lerobot("test/play", play_root, kappa_low=17, kappa_high=200, seed=3)
    longer = uniform.sample_batch(4000, torch.Generator().manual_seed(0))["window_length"].float().mean()
    assert longer > ds.sample_batch(4000, torch.Generator().manual_seed(0))["window_length"].float().mean()


def test_short_windows_mixed_into_scene_change_ones(play_root):
    """short_window_share: that share of start frames is capped at short_kappa_high; the rest keep their scene
    change."""
    from lerobot.configs.policies import PreTrainedConfig

    import lerobot_lfp
    from lerobot_lfp.data.scene_changes import mix_short_windows

    lerobot_lfp.register()

    horizons = np.full(10_000, 150)
    mixed = mix_short_windows(horizons, 0.5, 33, seed=1)
    assert set(np.unique(mixed)) == {33, 150} and abs((mixed == 33).mean() - 0.5) < 0.02
    assert mix_short_windows(horizons, 0.0, 33) is horizons
    with pytest.raises(ValueError, match="short_window_share must be in"):
        mix_short_windows(horizons, 1.5, 33)
    kw = dict(kappa_low=17, kappa_high=200, seed=3, window_sampling="scene_change")
    ds = InMemoryWindows.from_lerobot("test/play", play_root, short_window_share=0.5, short_kappa_high=33, **kw)
    full = InMemoryWindows.from_lerobot("test/play", play_root, **kw)
    kappa = ds.sample_batch(4000, torch.Generator().manual_seed(0))["window_length"]
    long_kappa = full.sample_batch(4000, torch.Generator().manual_seed(0))["window_length"]
    assert (kappa <= 33).float().mean() > (long_kappa <= 33).float().mean() + 0.2
    assert kappa.max() > 33  # the other half still reach their scene change
    gcbc = PreTrainedConfig.get_choice_class("gcbc")
    with pytest.raises(ValueError, match="short_window_share=0.5 mixes short windows into scene-change"):
        gcbc(short_window_share=0.5, window_sampling="uniform")
    with pytest.raises(ValueError, match="short_kappa_high=10"):
        gcbc(short_window_share=0.5, short_kappa_high=10, kappa_low=17)
