"""Do the policies' windows trained at their first step (`loss_step_position="start"`) see the goals the plain
reference MLP sees? Draws many (trained frame, goal) pairs both ways on the same play and prints the goal offsets'
mean and quantiles, the share within 32 frames, the trained frames' scene-change horizon and hand speed
(results/recipe/README.md, eighth session: the two agree within a frame / 0.1%).

    .venv/bin/python benchmarks/recipe_goal_offsets.py --draws 200000
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
from recipe_trials import build, simulate  # noqa: E402

MIN_OFFSET, MAX_HORIZON, SHORT_HIGH = 16, 200, 32


def reference_draws(s_all, starts, lengths, n: int, seed: int):
    """gc_mlp_reference.py's sampler: a frame with >16 frames left, a goal 16..H (half the time 16..32) ahead."""
    from lerobot_lfp.data.scene_changes import stream_horizons
    from lerobot_lfp.envs.scene import STATE_NAMES

    episode_of = np.repeat(np.arange(len(lengths)), lengths)
    end_of = (starts + lengths)[episode_of]
    usable = np.flatnonzero(end_of - np.arange(len(s_all)) > MIN_OFFSET)
    horizons = stream_horizons(s_all, starts, starts + lengths, STATE_NAMES, MIN_OFFSET, MAX_HORIZON)
    gen = np.random.default_rng(seed)
    t = gen.choice(usable, n)
    high = np.where(gen.random(n) < 0.5, horizons[t], SHORT_HIGH)
    offsets = np.minimum(t + gen.integers(MIN_OFFSET, high + 1), end_of[t] - 1) - t
    return t, offsets, horizons


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--draws", type=int, default=200_000)
    p.add_argument("--play-minutes", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    states, actions = simulate("play", a.play_minutes, 0)
    lengths = np.array([len(s) for s in states])
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    s_all = np.concatenate(states)
    t, ref_offsets, horizons = reference_draws(s_all, starts, lengths, a.draws, a.seed + 1)
    over = dict(loss_steps=1, loss_step_position="start", state_embedding_dim=0, relative_targets="standard",
                short_window_share=0.5)
    _, _, _, _, windows = build("gcbc", over, states, actions, None)
    kappa, episode, start = windows._draw_random(a.draws, torch.Generator().manual_seed(a.seed))
    offsets = (kappa - 1).numpy()
    frames = (torch.as_tensor(windows.episode_from)[episode] + start).numpy()
    for name, x in (("reference", ref_offsets), ("policy", offsets)):
        q = np.percentile(x, [10, 25, 50, 75, 90])
        print(f"{name:9s} goal offset mean {x.mean():.1f}, quantiles 10/25/50/75/90 {q}, share <= 32 "
              f"{(x <= 32).mean():.3f}")
    episode_of = np.repeat(np.arange(len(lengths)), lengths)
    speed = np.linalg.norm(np.diff(s_all[:, :3], axis=0, append=s_all[-1:, :3]), axis=1)
    for name, f in (("reference", t), ("policy", frames)):
        print(f"{name:9s} trained frames: horizon mean {horizons[f].mean():.1f}, position in episode mean "
              f"{(f - starts[episode_of[f]]).mean():.0f}, hand speed mean {speed[f].mean():.5f}")


if __name__ == "__main__":
    main()
