"""`lerobot-lfp train`: lerobot-train, argument for argument and loop for loop, with windows from memory.

Stock lerobot-train has no hook for a dataset or sampler: it loads every window through `LeRobotDataset`
(~300-500 windows/s of 32 state frames here, far fewer with cameras), which starves the policy. This
entry point runs LeRobot's own `lerobot_train.main` (logging, checkpoints, `--resume`, in-training eval,
accelerate) and only swaps the dataset it builds for `InMemoryWindows`: the play streams held in contiguous
tensors, cameras decoded once into a uint8 memory map, and kappa and the window start drawn uniformly per item.
The swap is a patch of `lerobot.scripts.lerobot_train.make_dataset` scoped to this call.
"""

from __future__ import annotations

import sys
from unittest import mock

import torch

FAST_PATH_POLICIES = ("lmp", "gcbc", "bc", "mtbc")


class FreshWindows(torch.utils.data.Dataset):
    """The dataset lerobot-train sees: its index only seeds a draw, and each pass over it draws anew.

    LeRobot cycles its DataLoader; without a new epoch per pass every epoch would repeat the same windows.
    """

    def __init__(self, windows, meta, episodes: list[int] | None = None) -> None:
        self.windows = windows
        self.meta = meta
        # Read by lerobot-train's EpisodeAwareSampler (None = all): it then draws global frame indices of
        # these episodes, which only seed a draw here (taken modulo the number of windows).
        self.episodes = episodes
        self._calls = 0

    @property
    def num_frames(self) -> int:
        return self.windows.num_frames

    @property
    def num_episodes(self) -> int:
        return self.windows.num_episodes

    def __len__(self) -> int:
        return len(self.windows)

    def __getitem__(self, i: int) -> dict:
        self.windows.set_epoch(self._calls // len(self.windows))
        self._calls += 1
        return self.windows[i % len(self.windows)]


def make_window_dataset(cfg) -> FreshWindows:
    """Replacement for `lerobot.datasets.factory.make_dataset` (same argument: the TrainPipelineConfig)."""
    from lerobot.configs.types import FeatureType
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from lerobot.datasets.utils import dataset_to_policy_features

    from lerobot_lfp.data.windows import InMemoryWindows

    if cfg.policy.type not in FAST_PATH_POLICIES:
        raise ValueError(f"lerobot-lfp train serves windows to {FAST_PATH_POLICIES}, not {cfg.policy.type!r}; "
                         "use lerobot-train for other policy types")
    meta = LeRobotDatasetMetadata(cfg.dataset.repo_id, root=cfg.dataset.root, revision=cfg.dataset.revision)
    cameras = [k for k, ft in dataset_to_policy_features(meta.features).items() if ft.type is FeatureType.VISUAL]
    image_keys = cameras if cfg.policy.image_keys is None else list(cfg.policy.image_keys)
    windows = InMemoryWindows.from_lerobot(cfg.dataset.repo_id, meta.root, image_keys=image_keys,
                                           video_backend=cfg.dataset.video_backend if cameras else "pyav",
                                           kappa_low=cfg.policy.kappa_low, kappa_high=cfg.policy.kappa_high,
                                           episodes=cfg.dataset.episodes, seed=cfg.seed or 0)
    return FreshWindows(windows, meta, cfg.dataset.episodes)


def main(argv: list[str] | None = None) -> None:
    """Run lerobot-train's main with `argv` (default: this process's arguments after `train`)."""
    from lerobot.scripts import lerobot_train

    args = sys.argv[1:] if argv is None else argv
    saved = sys.argv
    sys.argv = ["lerobot-train", *args]
    try:
        with mock.patch.object(lerobot_train, "make_dataset", make_window_dataset):
            lerobot_train.main()
    finally:
        sys.argv = saved
