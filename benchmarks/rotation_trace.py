"""What a policy does on a rotation's seeded cases, phase by phase, against the expert's grasp.

Per case: success, steps; the step the gripper first closes, the hand's yaw then against the expert's grasp yaw
(`expert.rotate_grasp_yaw` from the case's start: the fingers must close across the block's short sides), the hand's
distance from the block then; whether the block was ever held and lifted; the most it turned (signed, degrees; the
oracle wants > 60 in the task's direction with the tilt changed < 30) and the tilt's change at that moment, and the
most it turned while the tilt was within the oracle's bound; how often the gripper command flipped. It separates a
grasp that never closes or closes crooked from a turn that is too small or tips the block. Usage:

    .venv/bin/python benchmarks/rotation_trace.py <checkpoint>/pretrained_model --task rotate_right --cases 8
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from lerobot.utils.random_utils import set_seed

from lerobot_lfp.envs.expert import rotate_grasp_yaw
from lerobot_lfp.envs.tasks import ROTATE_MAX_TILT, snapshot, yaw_change
from lerobot_lfp.envs.test_cases import current_yaw
from lerobot_lfp.evaluation.runner import load_policy, policy_action, task_rollout_env


def wrapped_degrees(a: float) -> float:
    return float((np.degrees(a) + 180.0) % 360.0 - 180.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--task", default="rotate_right", choices=("rotate_left", "rotate_right"))
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--split", default="val")
    args = ap.parse_args()
    torch.set_num_threads(1)
    sign = 1.0 if args.task == "rotate_left" else -1.0
    loaded = load_policy(args.checkpoint, device="cpu")
    cfg, venv, env_pre, env_post = task_rollout_env(loaded, args.task, 1, args.split)
    scene = venv.envs[0].unwrapped.scene
    wins, rows = 0, []
    for seed in range(args.cases):
        set_seed(0)
        loaded.policy.reset()
        obs, _ = venv.reset(seed=[seed])
        start = snapshot(scene)
        expert_yaw = rotate_grasp_yaw(scene, sign)
        close_step = close_yaw = close_dist = None
        held = lifted = False
        turned, tilt_then, level, flips, last_grip, win, steps = 0.0, 0.0, 0.0, 0, None, False, 0
        for steps in range(1, cfg.episode_length + 1):
            action = policy_action(loaded, venv, obs, env_pre, env_post)
            grip = float(action[0, -1]) > 0.5
            if last_grip is not None and grip != last_grip:
                flips += 1
            if grip and close_step is None:
                close_step, close_yaw = steps, current_yaw(scene)
                close_dist = float(np.linalg.norm(scene.tcp_pos[:2] - scene.block_pos[:2]))
            last_grip = grip
            obs, reward, terminated, truncated, _ = venv.step(action)
            if terminated[0] or truncated[0]:  # the vector env has already reset the scene for the next episode
                win = bool(reward[0] > 0)
                break
            now = snapshot(scene)
            held |= now.block.held
            lifted |= now.block.held and now.block.pos[2] - start.block.pos[2] > 0.01
            change = sign * yaw_change(start.block, now.block)
            tilt = abs(now.block.tilt - start.block.tilt)
            if change > turned:
                turned, tilt_then = change, tilt
            if tilt < ROTATE_MAX_TILT:
                level = max(level, change)
        wins += win
        off = None if close_yaw is None else wrapped_degrees(close_yaw - expert_yaw)
        rows.append((win, held, lifted, turned))
        print(f"case {seed}: success={win} steps={steps} block_tilt={start.block.tilt:.0f} first_close={close_step} "
              f"yaw_off_expert={None if off is None else round(off, 1)} dist_at_close="
              f"{None if close_dist is None else round(close_dist, 3)} held={held} lifted={lifted} "
              f"max_turn={turned:.0f} tilt_change_then={tilt_then:.0f} max_level_turn={level:.0f} "
              f"grip_flips={flips}", flush=True)
    rows = np.array(rows, dtype=float)
    print(f"{args.task}: {wins}/{args.cases} {args.split} cases solved; held {int(rows[:, 1].sum())}, lifted "
          f"{int(rows[:, 2].sum())}, mean max turn {rows[:, 3].mean():.0f} deg")


if __name__ == "__main__":
    main()
