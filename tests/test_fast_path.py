"""`lerobot-lfp train`'s dataset: lerobot-train's index only seeds a draw, and each pass draws new windows."""

import numpy as np
import torch

from lerobot_lfp.data.collect import collect, play_specs
from lerobot_lfp.data.windows import InMemoryWindows
from lerobot_lfp.train import FreshWindows


def test_each_pass_draws_new_windows_within_episodes(tmp_path):
    root = tmp_path / "play"
    collect(play_specs(0.2, seed=4, episode_minutes=0.1, cameras=(), image_size=32), root, "t/fw", workers=1,
            progress=False)
    windows = InMemoryWindows.from_lerobot("t/fw", root, kappa_low=16, kappa_high=32, seed=0)
    ds = FreshWindows(windows, meta=None)
    n = len(ds)
    first = [ds[i]["index"].item() for i in range(n)]
    second = [ds[i]["index"].item() for i in range(n)]
    assert first != second, "a second pass over the dataset repeated the first pass's windows"
    item = ds[3]
    k = int(item["window_length"])
    assert 16 <= k <= 32 and not item["action_is_pad"][:k].any() and item["action_is_pad"][k:].all()
    ep = int(item["episode_index"])
    start, end = int(windows.episode_from[ep]), int(windows.episode_to[ep])
    assert start <= item["index"].item() and item["index"].item() + k <= end
    np.testing.assert_array_equal(item["observation.state"][:k].numpy(),
                                  windows.state[item["index"].item():item["index"].item() + k].numpy())
    assert isinstance(item["action"], torch.Tensor)
