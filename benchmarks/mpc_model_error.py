"""Held-out prediction error of a trained `mpc` model, per part of the state and per horizon, against predicting
no change: the model's own check before any planning. Held-out episodes: those `lerobot-lfp train` kept out
(`--lfp.holdout`, every 20th by default).

    .venv/bin/python benchmarks/mpc_model_error.py outputs/mpc_state/checkpoints/006000/pretrained_model \
        --root outputs/reproduce/state/data/play --repo-id local/lfp_play
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

import lerobot_lfp

lerobot_lfp.register()

from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata  # noqa: E402

from lerobot_lfp.data.windows import InMemoryWindows  # noqa: E402
from lerobot_lfp.envs.scene import STATE_NAMES  # noqa: E402
from lerobot_lfp.evaluation.runner import load_policy  # noqa: E402
from lerobot_lfp.train import holdout_episodes  # noqa: E402

PARTS = {"hand position": ("ee_x", "ee_y", "ee_z"), "fingers": ("gripper_width",),
         "block position": ("block_x", "block_y", "block_z"), "door": ("door",), "drawer": ("drawer",),
         "lights": ("light_red", "light_green", "light_blue")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--root", required=True)
    ap.add_argument("--repo-id", required=True)
    ap.add_argument("--windows", type=int, default=1024)
    ap.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = ap.parse_args()
    torch.set_num_threads(1)
    loaded = load_policy(args.checkpoint, device="cpu")
    policy, cfg = loaded.policy, loaded.config
    meta = LeRobotDatasetMetadata(args.repo_id, root=args.root)
    episodes = holdout_episodes(list(range(meta.total_episodes)), 0.05)
    windows = InMemoryWindows.from_lerobot(args.repo_id, args.root, episodes=episodes, seed=12345, image_keys=[],
                                           kappa_low=cfg.kappa_low, kappa_high=cfg.kappa_high,
                                           window_frames=cfg.window_frames)
    batch = loaded.preprocessor(windows.get_batch(range(min(args.windows, len(windows)))))
    h = cfg.train_horizon
    state = batch["observation.state"]
    with torch.no_grad():
        encoded, _ = policy.codec.encode(batch["action"][:, :h], batch["observation.ee_pose"][:, :h])
        predicted = policy.model.rollout(state[:, 0], encoded).mean(0)  # the ensemble's mean, (B, H, D)
    truth, still = state[:, 1 : h + 1], state[:, :1]
    std = torch.as_tensor(meta.stats["observation.state"]["std"], dtype=torch.float32)
    steps = sorted({1, max(1, h // 2), h})
    lines = [f"Held-out play: episodes {episodes} of `{args.root}`, {state.shape[0]} windows. RMS error in the state's "
             "own units (m for positions and the door and drawer, 0-1 for the lights), model / no change:", "",
             "| part | " + " | ".join(f"after {k} step{'s' if k > 1 else ''}" for k in steps) + " |",
             "|---|" + "---|" * len(steps)]
    for part, names in PARTS.items():
        idx = [STATE_NAMES.index(n) for n in names]
        cells = []
        for k in steps:
            m = (((predicted[:, k - 1, idx] - truth[:, k - 1, idx]) * std[idx]) ** 2).mean().sqrt()
            n = (((still[:, 0, idx] - truth[:, k - 1, idx]) * std[idx]) ** 2).mean().sqrt()
            cells.append(f"{float(m):.4f} / {float(n):.4f}")
        lines.append(f"| {part} | " + " | ".join(cells) + " |")
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
