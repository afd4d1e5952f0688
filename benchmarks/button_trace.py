"""Where the hand goes on a button task's cases: its closest horizontal approach to the cap and the height there,
where it ends, and its last command, beside the goal's hand position.

Why: after 3,000+ steps the play policies press no button (tenth session); this shows whether the hand never
heads for the button, overshoots, or stops short (the commands settle: a fixed point of the policy). Usage:

    .venv/bin/python benchmarks/button_trace.py <checkpoint> --task push_green_button --cases 6 [--split val]
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np
import torch
from lerobot.utils.random_utils import set_seed

from lerobot_lfp.evaluation.runner import load_policy, policy_action, task_rollout_env

BUTTON_TASKS = ("push_red_button", "push_green_button", "push_blue_button")


def button_arguments(description: str) -> argparse.ArgumentParser:
    """The arguments every button probe takes: a checkpoint, the button task, how many cases, the split."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("checkpoint")
    ap.add_argument("--task", default="push_green_button", choices=BUTTON_TASKS)
    ap.add_argument("--cases", type=int, default=6)
    ap.add_argument("--split", default="val")
    return ap


def button_rollouts(checkpoint: str, task: str, split: str):
    """(policy, env config, vector env, its one env unwrapped, env pre- and postprocessor) for one button task's
    cases, single-threaded as the study's lanes run."""
    torch.set_num_threads(1)
    loaded = load_policy(checkpoint, device="cpu")
    cfg, venv, env_pre, env_post = task_rollout_env(loaded, task, 1, split)
    return loaded, cfg, venv, venv.envs[0].unwrapped, env_pre, env_post


def start_case(loaded, venv, env, task: str, seed: int):
    """Reset to case `seed` with the policy's state and the torch seed reset: (observation, scene, the cap's
    centre)."""
    set_seed(0)
    loaded.policy.reset()
    obs, _ = venv.reset(seed=[seed])
    scene = env.scene
    mujoco.mj_forward(scene.model, scene.data)
    cap = scene.geom_pos(scene.model.geom(f"button_{task.split('_')[1]}_cap").id).copy()
    return obs, scene, cap


def xyz(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(c):.3f}" for c in v) + ")"


def main() -> None:
    args = button_arguments(__doc__.split("\n\n")[0]).parse_args()
    loaded, cfg, venv, env, env_pre, env_post = button_rollouts(args.checkpoint, args.task, args.split)
    print("| case | success | closest to the cap (xy) | hand z there | hand at the end | last command | goal hand |\n"
          "|---|---|---|---|---|---|---|")
    for seed in range(args.cases):
        obs, scene, cap = start_case(loaded, venv, env, args.task, seed)
        goal = obs["robot_state"]["goal_state"][0][:3]
        trace, won, command = [], False, None
        for _ in range(cfg.episode_length):
            trace.append(scene.tcp_pos.copy())
            action = policy_action(loaded, venv, obs, env_pre, env_post)
            command = action[0, :3].copy()
            obs, reward, terminated, truncated, _ = venv.step(action)
            if terminated[0] or truncated[0]:
                won = bool(reward[0] > 0)
                break
        t = np.array(trace)
        d = np.linalg.norm(t[:, :2] - cap[:2], axis=1)
        i = int(d.argmin())
        print(f"| {seed} | {'yes' if won else 'no'} | {100 * d[i]:.1f} cm | {t[i, 2]:.3f} | {xyz(t[-1])} "
              f"| {xyz(command)} | {xyz(goal)} |", flush=True)


if __name__ == "__main__":
    main()
