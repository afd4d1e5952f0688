"""`lerobot-lfp train`: lerobot-train, argument for argument and loop for loop, with windows from memory.

Stock lerobot-train has no hook for a dataset or sampler: it loads every window through `LeRobotDataset`
(~300-500 windows/s of 32 state frames here, far fewer with cameras), which starves the policy. This
entry point runs LeRobot's own `lerobot_train.main` (logging, checkpoints, `--resume`, in-training eval,
accelerate) and only swaps the dataset it builds for `InMemoryWindows`: the play streams held in contiguous
tensors, cameras decoded once into a uint8 memory map, and kappa and the window start drawn uniformly per item.
The swap is a patch of lerobot-train's dataset factory scoped to this call (`lerobot_compat.patch_train_dataset`:
`make_dataset` in 0.4.4, `make_train_eval_datasets` in 0.6).

Validation while training, as calvin_agent reports it: `--lfp.holdout=F` (default 0.05) of the episodes
(every round(1/F)-th, none when fewer than 1/F episodes) are kept out of training, and every `--lfp.val_freq`
optimizer steps (default 500) the policy's loss on a fixed set of their windows is logged and appended to
`<output_dir>/validation.jsonl`: the action loss, for lmp under both the recognition's and the proposal's
plan, and the gripper's accuracy. These two flags are this command's own; the rest go to lerobot-train.
"""

from __future__ import annotations

import json
import logging
import sys
from dataclasses import dataclass
from pathlib import Path
from unittest import mock

import torch

FAST_PATH_POLICIES = ("lmp", "gcbc", "bc", "mtbc", "mpc")
VALIDATION_WINDOWS = 512


@dataclass
class HoldoutOptions:
    holdout: float = 0.05
    val_freq: int = 500


def split_lfp_args(argv: list[str]) -> tuple[HoldoutOptions, list[str]]:
    """Take `--lfp.holdout=F` and `--lfp.val_freq=N` out of lerobot-train's arguments."""
    opts, rest = HoldoutOptions(), []
    for arg in argv:
        if not arg.startswith("--lfp."):
            rest.append(arg)
            continue
        name, _, value = arg[len("--lfp."):].partition("=")
        try:
            if name == "holdout":
                opts.holdout = float(value)
            elif name == "val_freq":
                opts.val_freq = int(value)
            else:
                raise ValueError(f"unknown option {arg!r}; lerobot-lfp train takes --lfp.holdout and --lfp.val_freq")
        except ValueError as e:
            if "unknown option" in str(e):
                raise
            raise ValueError(f"{arg!r}: expected a number after '='") from e
    if not 0.0 <= opts.holdout <= 0.5:
        raise ValueError(f"--lfp.holdout={opts.holdout}: expected a share of the episodes in [0, 0.5]")
    if opts.val_freq < 0:
        raise ValueError(f"--lfp.val_freq={opts.val_freq}: expected >= 0 (0 turns validation off)")
    return opts, rest


def holdout_episodes(episodes: list[int], share: float) -> list[int]:
    """Every round(1/share)-th episode; none when there are fewer than that many."""
    if share <= 0:
        return []
    every = max(2, round(1 / share))
    return [e for i, e in enumerate(episodes) if i % every == every - 1]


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

    # 0.6's EpisodeAwareSampler maps global frame indices through this when a dataset holds a subset of episodes;
    # here any index only seeds a draw, so none is needed.
    absolute_to_relative_idx = None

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

    def __getitems__(self, indices: list[int]) -> list[dict]:
        """A whole batch from one vectorised gather (torch's DataLoader calls this instead of `__getitem__` per
        item): the same windows as item by item, at a fraction of the per-item overhead. A batch that straddles
        a pass boundary is drawn in the pass of its first item."""
        n = len(self.windows)
        self.windows.set_epoch(self._calls // n)
        self._calls += len(indices)
        batch = self.windows.get_batch([int(i) % n for i in indices])
        return [{key: value[j] for key, value in batch.items()} for j in range(len(indices))]


def make_window_dataset(cfg, holdout: float = 0.0, held_out: dict | None = None) -> FreshWindows:
    """Replacement for `lerobot.datasets.factory.make_dataset` (same argument: the TrainPipelineConfig).

    With `holdout` > 0, the held-out episodes' windows land in `held_out["windows"]` (with the metadata).
    """
    from lerobot.configs.types import FeatureType
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from lerobot_lfp.data.windows import InMemoryWindows
    from lerobot_lfp.lerobot_compat import dataset_to_policy_features
    from lerobot_lfp.policies.common.dataset_fit import fit_config_to_dataset

    if cfg.policy.type not in FAST_PATH_POLICIES:
        raise ValueError(f"lerobot-lfp train serves windows to {FAST_PATH_POLICIES}, not {cfg.policy.type!r}; "
                         "use lerobot-train for other policy types")
    meta = LeRobotDatasetMetadata(cfg.dataset.repo_id, root=cfg.dataset.root, revision=cfg.dataset.revision)
    fit_config_to_dataset(cfg.policy, meta)  # the playground-only defaults this dataset cannot take, before the windows
    cameras = [k for k, ft in dataset_to_policy_features(meta.features).items() if ft.type is FeatureType.VISUAL]
    image_keys = cameras if cfg.policy.image_keys is None else list(cfg.policy.image_keys)
    frame_arrays = None
    if getattr(cfg.policy, "uses_vision", False):  # windows of cached embeddings in place of images
        image_keys, frame_arrays = [], pixel_embeddings(cfg.policy, meta)
    all_episodes = list(cfg.dataset.episodes) if cfg.dataset.episodes is not None else list(range(meta.total_episodes))
    val_episodes = holdout_episodes(all_episodes, holdout)
    train_episodes = [e for e in all_episodes if e not in set(val_episodes)]

    def windows_of(episodes, seed):
        return InMemoryWindows.from_lerobot(cfg.dataset.repo_id, meta.root, image_keys=image_keys,
                                            video_backend=cfg.dataset.video_backend if cameras else "pyav",
                                            kappa_low=cfg.policy.kappa_low, kappa_high=cfg.policy.kappa_high,
                                            episodes=episodes, seed=seed, window_frames=cfg.policy.window_frames,
                                            window_sampling=cfg.policy.window_sampling,
                                            short_window_share=cfg.policy.short_window_share,
                                            short_kappa_high=cfg.policy.short_kappa_high,
                                            frame_arrays=frame_arrays,
                                            goal_delay_frames=getattr(cfg.policy, "goal_delay_frames", 0),
                                            goal_delay_share=getattr(cfg.policy, "goal_delay_share", 1.0),
                                            compound_window_share=getattr(cfg.policy, "compound_window_share", 0.0))

    selected = None if cfg.dataset.episodes is None and not val_episodes else train_episodes
    windows = windows_of(selected, cfg.seed or 0)
    if held_out is not None and val_episodes:
        held_out.update(windows=windows_of(val_episodes, 12345), meta=meta, episodes=val_episodes)
        logging.info("validation: %d held-out episodes %s", len(val_episodes), val_episodes)
    return FreshWindows(windows, meta, selected)


def pixel_embeddings(policy_cfg, meta) -> dict:
    """A pixel policy's training inputs from its cameras: the frozen encoder's embedding of every frame, cached."""
    from lerobot_lfp.vision.embedding_cache import load_or_build_embeddings
    from lerobot_lfp.vision.encoder import load_encoder, weights_digest

    if policy_cfg.vision_encoder_path is None:
        raise ValueError("training a pixel policy needs its encoder folder: set --policy.vision_encoder_path")
    encoder = load_encoder(policy_cfg.vision_encoder_path)
    if weights_digest(encoder) != policy_cfg.vision_encoder_digest:
        raise ValueError(f"the encoder at {policy_cfg.vision_encoder_path} is not the one this policy was configured "
                         f"with (digest {weights_digest(encoder)}, config {policy_cfg.vision_encoder_digest})")
    return load_or_build_embeddings(meta.root, meta, encoder)


class Validator:
    """Every `every` optimizer steps: the policy's losses on a fixed batch of held-out windows, logged."""

    def __init__(self, held_out: dict, every: int, output_dir: Path | None, start_step: int = 0) -> None:
        self.held_out, self.every, self.output_dir = held_out, every, output_dir
        self.step = start_step  # a resumed run goes on counting from its checkpoint's step
        self._batch = None

    def __call__(self, policy) -> dict | None:
        self.step += 1
        if not self.every or "windows" not in self.held_out or self.step % self.every:
            return None
        metrics = {"step": self.step, **policy.validation_metrics(self._prepared(policy))}
        logging.info("validation " + " ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                                              for k, v in metrics.items()))
        if self.output_dir is not None:
            Path(self.output_dir).mkdir(parents=True, exist_ok=True)
            with open(Path(self.output_dir) / "validation.jsonl", "a") as f:
                f.write(json.dumps(metrics) + "\n")
        return metrics

    def _prepared(self, policy) -> dict:
        if self._batch is None:
            from lerobot.policies.factory import make_pre_post_processors

            windows = self.held_out["windows"]
            pre, _ = make_pre_post_processors(policy.config, dataset_stats=self.held_out["meta"].stats)
            self._batch = pre(windows.get_batch(range(min(VALIDATION_WINDOWS, len(windows)))))
        return self._batch


def resumed_step(cfg) -> int:
    """The optimizer step a `--resume=true` run starts from (LeRobot's training_state/training_step.json), else 0."""
    if not getattr(cfg, "resume", False) or getattr(cfg, "checkpoint_path", None) is None:
        return 0
    path = Path(cfg.checkpoint_path) / "training_state" / "training_step.json"
    return int(json.loads(path.read_text())["step"]) if path.exists() else 0


def check_policy_path_arg(args: list[str]) -> None:
    """Fine-tuning a saved policy (`--policy.path`): lerobot-train loads its processors with LeRobot's loader, which
    imports and calls the classes they name; refuse unregistered ones first (`lerobot_compat.check_processor_steps`)."""
    from lerobot_lfp.evaluation.cli_eval import _policy_path_arg
    from lerobot_lfp.lerobot_compat import check_processor_steps

    path = _policy_path_arg(args)
    if path:
        check_processor_steps(path)


def main(argv: list[str] | None = None) -> None:
    """Run lerobot-train's main with `argv` (default: this process's arguments after `train`)."""
    from lerobot.scripts import lerobot_train

    from lerobot_lfp.lerobot_compat import patch_train_dataset, translate_train_args

    opts, args = split_lfp_args(sys.argv[1:] if argv is None else argv)
    args = translate_train_args(args)  # --eval_freq (0.4.4) or --env_eval_freq (0.6): either works here
    check_policy_path_arg(args)
    held_out: dict = {}
    state: dict = {}
    original_update = lerobot_train.update_policy

    def make_dataset(cfg):
        state["validator"] = Validator(held_out, opts.val_freq, cfg.output_dir, resumed_step(cfg))
        return make_window_dataset(cfg, opts.holdout, held_out)

    def update_policy(train_metrics, policy, batch, optimizer, grad_clip_norm, accelerator, *rest, **kwargs):
        out = original_update(train_metrics, policy, batch, optimizer, grad_clip_norm, accelerator, *rest, **kwargs)
        if accelerator is None or accelerator.is_main_process:
            unwrapped = policy if accelerator is None else accelerator.unwrap_model(policy, keep_fp32_wrapper=True)
            state["validator"](unwrapped)
        return out

    saved = sys.argv
    sys.argv = ["lerobot-train", *args]
    try:
        # lerobot-train hides its progress bar only under slurm; a log file (no terminal) gets no bar either,
        # else every redraw lands in it (about 10 MB for one of the study's runs).
        with (patch_train_dataset(lerobot_train, make_dataset),
              mock.patch.object(lerobot_train, "update_policy", update_policy),
              mock.patch.object(lerobot_train, "inside_slurm", lambda: not sys.stderr.isatty())):
            lerobot_train.main()
    finally:
        sys.argv = saved
