"""A diagnostic, never an input: how much of the desk's object state a frozen encoder's embeddings hold, as the R^2
of a ridge regression from the embeddings (every camera, side by side) to each object part, fitted on the encoder's
training episodes and scored on held-out episodes of the same play."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from lerobot_lfp.vision.embedding_cache import encode_frames
from lerobot_lfp.vision.encoder import load_encoder
from lerobot_lfp.vision.play_frames import load_play_frames

# Parts of the playground's state scored, grouped as the tasks use them.
PROBE_GROUPS = {"block_xyz": ["block_x", "block_y", "block_z"], "block_quat": ["block_qw", "block_qx", "block_qy",
                "block_qz"], "door": ["door"], "drawer": ["drawer"],
                "buttons": ["button_red", "button_green", "button_blue"],
                "lights": ["light_red", "light_green", "light_blue"]}


def ridge_predict(x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, alpha: float) -> np.ndarray:
    """Ridge regression with an unpenalised intercept, in closed form."""
    mx, my = x_train.mean(0), y_train.mean(0)
    xc = (x_train - mx).astype(np.float64)
    w = np.linalg.solve(xc.T @ xc + alpha * np.eye(xc.shape[1]), xc.T @ (y_train - my))
    return (x_test - mx) @ w + my


def probe(encoder_dir: str | Path, root: str | Path, holdout_episodes: list[int], alpha: float = 1.0,
          stride: int = 3) -> dict:
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from lerobot_lfp.data.frames import STATE_KEY, read_frames

    encoder = load_encoder(encoder_dir)
    frames = load_play_frames(root, encoder.cameras)
    meta = LeRobotDatasetMetadata("local/probe", root=Path(root))
    state, _, _ = read_frames(Path(root), meta)
    names = list(meta.features[STATE_KEY]["names"])
    held = set(holdout_episodes)
    train_idx, test_idx = [], []
    for e, (a, b) in enumerate(zip(frames.episode_from, frames.episode_to, strict=True)):
        (test_idx if e in held else train_idx).append(np.arange(a, b, stride))
    train_idx, test_idx = np.concatenate(train_idx), np.concatenate(test_idx)
    index = np.concatenate([train_idx, test_idx])
    x = np.concatenate([encode_frames(encoder, k, frames.images[k][index]) for k in encoder.cameras], axis=1)
    x_train, x_test = x[: len(train_idx)], x[len(train_idx):]
    out = {}
    for group, parts in PROBE_GROUPS.items():
        cols = [names.index(p) for p in parts]
        y_train, y_test = state[train_idx][:, cols], state[test_idx][:, cols]
        pred = ridge_predict(x_train, y_train, x_test, alpha)
        ss_res = ((pred - y_test) ** 2).sum(0)
        ss_tot = ((y_test - y_test.mean(0)) ** 2).sum(0).clip(min=1e-12)
        out[group] = round(float(np.mean(1 - ss_res / ss_tot)), 3)
    return out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--encoder", type=Path, required=True)
    p.add_argument("--root", type=Path, required=True)
    p.add_argument("--holdout", type=float, default=0.2, help="the last share of episodes, scored")
    args = p.parse_args(argv)
    cfg = json.loads((args.encoder / "encoder_config.json").read_text())
    train = set(cfg.get("train_episodes", []))
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    n = LeRobotDatasetMetadata("local/probe", root=args.root).total_episodes
    held = [e for e in range(n) if e not in train] or list(range(n - max(1, int(round(args.holdout * n))), n))
    print(json.dumps({"encoder": str(args.encoder), "holdout_episodes": held, **probe(args.encoder, args.root, held)}))


if __name__ == "__main__":
    main()
