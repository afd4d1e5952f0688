"""A policy's success on a task's cases with some parts of the goal state replaced by the start's: does the policy
lean on those parts of the goal?

`--goal-dz` also moves the goal's hand height (the goal of a press records where the hand stopped on the cap, while
the operator's commands push ~1 cm further down).

Why (tenth session): the play policies stop pressing buttons after 1,500-3,000 steps on the study's play. A pressed
button's joint is ~13 standard deviations from its mean (the joint moves 14 mm and play's std is 1 mm), so the goal's
button dims are the largest inputs the network sees; blanking them (the start's value: not pressed) leaves the light
as the only sign of the press. Usage:

    .venv/bin/python benchmarks/goal_dims_probe.py <checkpoint> --task push_green_button --cases 8 --blank button_
"""

from __future__ import annotations

import argparse

import torch
from lerobot.utils.random_utils import set_seed

from lerobot_lfp.envs.scene import STATE_INDEX, STATE_NAMES
from lerobot_lfp.evaluation.runner import load_policy, rollout_success, task_rollout_env

EE_Z = STATE_INDEX["ee_z"]


def success(loaded, task: str, cases: int, split: str, blank: list[int], dz: float = 0.0) -> int:
    cfg, venv, env_pre, env_post = task_rollout_env(loaded, task, 1, split)
    env = venv.envs[0].unwrapped
    wins = 0
    for seed in range(cases):
        set_seed(0)
        loaded.policy.reset()
        obs, _ = venv.reset(seed=[seed])
        if blank or dz:
            env._goal_state = env._goal_state.copy()  # not the cached case's own array
            env._goal_state[blank] = obs["agent_pos"][0][blank]  # the goal the policy sees each step from now on
            env._goal_state[EE_Z] += dz
            obs["robot_state"]["goal_state"][0] = env._goal_state
        wins += rollout_success(loaded, venv, obs, env_pre, env_post, cfg.episode_length)
    venv.close()
    return wins


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--task", default="push_green_button")
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--split", default="val")
    ap.add_argument("--blank", nargs="+", default=["button_"], help="observation.state name prefixes to blank")
    ap.add_argument("--goal-dz", type=float, default=0.0, help="also move the goal's hand height by this (m)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    blank = [i for i, n in enumerate(STATE_NAMES) if n.startswith(tuple(args.blank))]
    if not blank:
        raise ValueError(f"--blank {args.blank} matches none of observation.state's names {list(STATE_NAMES)}")
    loaded = load_policy(args.checkpoint, device="cpu")
    as_given = success(loaded, args.task, args.cases, args.split, [])
    blanked = success(loaded, args.task, args.cases, args.split, blank)
    names = [STATE_NAMES[i] for i in blank]
    print(f"| {args.task}, {args.cases} {args.split} cases | success |\n|---|---|")
    print(f"| goal as given | {as_given}/{args.cases} |\n| goal with {', '.join(names)} from the start | "
          f"{blanked}/{args.cases} |")
    if args.goal_dz:
        lowered = success(loaded, args.task, args.cases, args.split, [], args.goal_dz)
        print(f"| goal with the hand {100 * args.goal_dz:+.1f} cm in height | {lowered}/{args.cases} |")


if __name__ == "__main__":
    main()
