"""Train the frozen camera encoder on play frames, with no labels and no object state.

Objectives (`--objective`):
- ``action``: goal-conditioned action prediction. From the embeddings of frame t and of a frame k ~ U{1..k_max} later
  in the same episode (every camera), plus frame t's proprioception, predict the next `chunk` actions (the hand's
  moves relative to its pose at t, and the gripper). To tell where the hand must go next, the embedding has to say
  where the block, door, drawer and buttons are and what the goal changed.
- ``reconstruct``: an autoencoder per camera (pixels back from the embedding).
- ``both``: their sum.
Random-shift augmentation (DrQ: pad 4, random crop) on every frame fed to the encoder.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from lerobot_lfp.vision.encoder import CameraEncoders, EncoderSpec, freeze, save_encoder
from lerobot_lfp.vision.play_frames import PlayFrames, load_play_frames

OBJECTIVES = ("action", "reconstruct", "both")


def random_shift(x: Tensor, pad: int, generator: torch.Generator) -> Tensor:
    """DrQ's augmentation: replicate-pad by `pad` and crop back at a random offset per image."""
    if pad == 0:
        return x
    n, _, h, w = x.shape
    padded = nn.functional.pad(x, (pad, pad, pad, pad), mode="replicate")
    offsets = torch.randint(0, 2 * pad + 1, (n, 2), generator=generator).tolist()
    return torch.stack([padded[i, :, dy:dy + h, dx:dx + w] for i, (dy, dx) in enumerate(offsets)])


class Decoder(nn.Module):
    """(N, D) -> (N, 3, S, S): linear to 8x8 maps, three stride-2 transposed convs."""

    def __init__(self, embedding_dim: int, image_size: int, width: int = 64) -> None:
        super().__init__()
        self.side = image_size // 8
        self.width = width
        self.fc = nn.Linear(embedding_dim, width * self.side * self.side)
        self.deconvs = nn.Sequential(
            nn.ReLU(), nn.ConvTranspose2d(width, width, 4, 2, 1), nn.ReLU(),
            nn.ConvTranspose2d(width, 32, 4, 2, 1), nn.ReLU(), nn.ConvTranspose2d(32, 3, 4, 2, 1))

    def forward(self, z: Tensor) -> Tensor:
        return self.deconvs(self.fc(z).reshape(-1, self.width, self.side, self.side))


def relative_actions(frames: PlayFrames, t: np.ndarray, chunk: int) -> np.ndarray:
    """(B, chunk, A) targets: the hand position commands minus the hand position at t (the first 3 parts of
    proprioception are the hand's x, y, z), the rest of the action as recorded; steps past the episode's end repeat
    its last action."""
    ends = frames.episode_to[np.searchsorted(frames.episode_to, t, side="right")] - 1
    steps = np.minimum(t[:, None] + np.arange(chunk)[None], ends[:, None])
    a = frames.action[steps].copy()
    a[..., :3] -= frames.proprio[t][:, None, :3]
    return a


class ActionHead(nn.Module):
    def __init__(self, n_cameras: int, embedding_dim: int, proprio_dim: int, chunk: int, action_dim: int) -> None:
        super().__init__()
        self.chunk, self.action_dim = chunk, action_dim
        self.net = nn.Sequential(nn.Linear(2 * n_cameras * embedding_dim + proprio_dim, 512), nn.ReLU(),
                                 nn.Linear(512, 512), nn.ReLU(), nn.Linear(512, chunk * action_dim))

    def forward(self, current: Tensor, goal: Tensor, proprio: Tensor) -> Tensor:
        return self.net(torch.cat([current, goal, proprio], -1)).reshape(-1, self.chunk, self.action_dim)


def _episode_of(frames: PlayFrames, t: np.ndarray) -> np.ndarray:
    return np.searchsorted(frames.episode_to, t, side="right")


def train_encoder(frames: PlayFrames, spec: EncoderSpec, objective: str, steps: int, batch: int = 64,
                  lr: float = 3e-4, k_max: int = 32, chunk: int = 8, pad: int = 4, seed: int = 0,
                  episodes: np.ndarray | None = None, log_every: int = 100, log=print) -> CameraEncoders:
    """An encoder trained `steps` steps on `frames` (only `episodes`' frames when given), then frozen with its
    embeddings' mean and std fitted on those frames."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective {objective!r} is not one of {OBJECTIVES}")
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(seed)
    encoder = CameraEncoders(spec)
    eps = np.arange(len(frames.episode_from)) if episodes is None else np.asarray(episodes)
    starts = np.concatenate([np.arange(frames.episode_from[e], frames.episode_to[e] - 1) for e in eps])
    use_action = objective in ("action", "both")
    use_recon = objective in ("reconstruct", "both")
    modules: list[nn.Module] = [encoder]
    if use_action:
        head = ActionHead(len(spec.cameras), spec.embedding_dim, frames.proprio.shape[1], chunk,
                          frames.action.shape[1])
        sample = relative_actions(frames, rng.choice(starts, 4096), chunk).reshape(-1, frames.action.shape[1])
        a_mean = torch.tensor(sample.mean(0))
        a_std = torch.tensor(sample.std(0) + 1e-3)
        p_mean = torch.tensor(frames.proprio[starts].mean(0))
        p_std = torch.tensor(frames.proprio[starts].std(0) + 1e-3)
        modules.append(head)
    if use_recon:
        decoders = nn.ModuleDict({k.replace(".", "__"): Decoder(spec.embedding_dim, spec.image_size)
                                  for k in spec.cameras})
        modules.append(decoders)
    params = [p for m in modules for p in m.parameters()]
    optimizer = torch.optim.Adam(params, lr=lr)
    t0 = time.perf_counter()
    for step in range(1, steps + 1):
        t = rng.choice(starts, batch)
        ends = frames.episode_to[_episode_of(frames, t)] - 1
        g = np.minimum(t + rng.integers(1, k_max + 1, batch), ends)
        loss = torch.zeros(())
        parts = {}
        cur, goal = [], []
        for key in spec.cameras:
            both = torch.from_numpy(frames.images[key][np.concatenate([t, g])]).movedim(-1, 1).float() / 255.0
            z = encoder.raw(key, random_shift(both, pad, gen))
            cur.append(z[:batch])
            goal.append(z[batch:])
            if use_recon:
                recon = decoders[key.replace(".", "__")](z[:batch])
                r = nn.functional.mse_loss(recon, both[:batch])
                parts[f"recon_{key.rsplit('.', 1)[-1]}"] = r.item()
                loss = loss + r * 100.0
        if use_action:
            target = (torch.from_numpy(relative_actions(frames, t, chunk)) - a_mean) / a_std
            proprio = (torch.from_numpy(frames.proprio[t]) - p_mean) / p_std
            pred = head(torch.cat(cur, -1), torch.cat(goal, -1), proprio)
            a = nn.functional.mse_loss(pred, target)
            parts["action"] = a.item()
            loss = loss + a
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        if step % log_every == 0 or step == steps:
            log(f"step {step}/{steps} loss {loss.item():.4f} "
                + " ".join(f"{k} {v:.4f}" for k, v in parts.items()) + f" ({time.perf_counter() - t0:.0f} s)")
    freeze(encoder)
    fit_standardisation(encoder, frames, starts, rng)
    return encoder


@torch.no_grad()
def fit_standardisation(encoder: CameraEncoders, frames: PlayFrames, starts: np.ndarray, rng, n: int = 8192) -> None:
    sample = np.sort(rng.choice(starts, min(n, len(starts)), replace=False))
    for i, key in enumerate(encoder.cameras):
        x = torch.from_numpy(np.asarray(frames.images[key][sample])).movedim(-1, 1).float() / 255.0
        z = torch.cat([encoder.raw(key, x[j:j + 512]) for j in range(0, len(x), 512)])
        encoder.mean[i] = z.mean(0)
        encoder.std[i] = z.std(0).clamp(min=1e-3)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--root", type=Path, required=True, help="play dataset with cameras")
    p.add_argument("--out", type=Path, required=True, help="encoder folder to write")
    p.add_argument("--cameras", default="static,gripper")
    p.add_argument("--objective", choices=OBJECTIVES, default="action")
    p.add_argument("--steps", type=int, default=4000)
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--embedding-dim", type=int, default=64)
    p.add_argument("--k-max", type=int, default=32)
    p.add_argument("--pad", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--holdout", type=float, default=0.0, help="share of episodes left out of training (the probe's)")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    cams = [c if c.startswith("observation.images.") else f"observation.images.{c}" for c in args.cameras.split(",")]
    frames = load_play_frames(args.root, cams)
    size = frames.images[cams[0]].shape[1]
    spec = EncoderSpec(cameras=cams, image_size=size, embedding_dim=args.embedding_dim)
    n_eps = len(frames.episode_from)
    train_eps = np.arange(n_eps - int(round(args.holdout * n_eps)))
    t0 = time.perf_counter()
    encoder = train_encoder(frames, spec, args.objective, args.steps, batch=args.batch, lr=args.lr,
                            k_max=args.k_max, pad=args.pad, seed=args.seed, episodes=train_eps)
    save_encoder(encoder, args.out, extra={"objective": args.objective, "steps": args.steps, "batch": args.batch,
                                           "train_episodes": train_eps.tolist(), "dataset": str(args.root),
                                           "train_seconds": round(time.perf_counter() - t0, 1)})
    print(json.dumps({"out": str(args.out), "seconds": round(time.perf_counter() - t0, 1)}))


if __name__ == "__main__":
    main()
