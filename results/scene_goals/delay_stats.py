"""What delayed hindsight goals look like on a play dataset: the share of windows whose goal is delayed, the delay,
and how far the hand moved between the window's end and its goal (the scene-goal arm's sampler settings).

    python results/scene_goals/delay_stats.py PLAY_ROOT
"""

from __future__ import annotations

import sys

import torch

from lerobot_lfp.data.windows import InMemoryWindows

REST = torch.tensor([0.36, 0.0, 0.26])  # envs.expert.REST_POS: where a withdrawn-hand goal leaves the hand


def main(root: str) -> None:
    ds = InMemoryWindows.from_lerobot("local/lfp_play", root, kappa_low=17, kappa_high=200, window_frames=201, seed=0,
                                      window_sampling="scene_change", short_window_share=0.5, short_kappa_high=33,
                                      goal_delay_frames=90, goal_delay_share=0.5)
    b = ds.sample_batch(20000, torch.Generator().manual_seed(0))
    d, s = b["goal_delay"], b["observation.state"]
    late = d > 0
    moved = (s[:, -1, :3] - s[:, -2, :3]).norm(dim=-1)
    near_rest = (s[:, -1, :3] - REST).norm(dim=-1) < 0.1
    print(f"windows with a delayed goal: {float(late.float().mean()):.3f} of 20,000")
    print(f"delay among them: mean {float(d[late].float().mean()):.1f}, median {float(d[late].float().median()):.0f} "
          "frames")
    print(f"hand moved from the window's end to its goal: mean {float(moved[late].mean()):.3f} m, "
          f"more than 5 cm in {float((moved[late] > 0.05).float().mean()):.3f}")
    print(f"goal hand within 10 cm of the rest pose: delayed goals {float(near_rest[late].float().mean()):.3f}, "
          f"the others {float(near_rest[~late].float().mean()):.3f}")
    still = float((ds.still >= 30).float().mean())
    print(f"frames whose scene stays still for 30 frames or more after them: {still:.3f}")


if __name__ == "__main__":
    main(sys.argv[1])
