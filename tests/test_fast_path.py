"""`lerobot-lfp train`'s dataset: lerobot-train's index only seeds a draw, and each pass draws new windows."""

import numpy as np
import torch

from lerobot_lfp.data.windows import InMemoryWindows
from lerobot_lfp.train import FreshWindows


def test_each_pass_draws_new_windows_within_episodes(play_root):
    windows = InMemoryWindows.from_lerobot("test/play", play_root, kappa_low=16, kappa_high=32, seed=0)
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


def test_a_batch_from_getitems_is_the_same_windows_as_item_by_item(play_root):
    """torch's DataLoader fetches a batch through `__getitems__` (one vectorised gather): the windows, pads, indices
    and tasks are those of `__getitem__` item by item, and a DataLoader batch collates to the same tensors."""
    windows = InMemoryWindows.from_lerobot("test/play", play_root, kappa_low=16, kappa_high=32, seed=0)
    indices = [5, 0, 17, 5, len(windows) + 3]
    by_item = [FreshWindows(windows, meta=None)[i] for i in indices]  # fresh datasets: the first pass each
    batch = FreshWindows(windows, meta=None).__getitems__(indices)
    assert len(batch) == len(indices)
    for a, b in zip(by_item, batch, strict=True):
        assert a.keys() == b.keys()
        for key in a:
            if isinstance(a[key], torch.Tensor):
                torch.testing.assert_close(b[key], a[key], rtol=0, atol=0)
            else:
                assert b[key] == a[key]
    ds = FreshWindows(windows, meta=None)
    loaded = next(iter(torch.utils.data.DataLoader(ds, batch_size=4, sampler=[5, 0, 17, 5])))
    assert ds._calls == 4 and loaded["observation.state"].shape == (4, windows.window_frames, windows.state.shape[1])
    torch.testing.assert_close(loaded["observation.state"][1], by_item[1]["observation.state"])  # both index 0
