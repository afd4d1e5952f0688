"""How a policy's success on one task depends on where the hand starts: the task's seeded cases as they are, and with
only the arm moved (hand lowered to `--low-z` above the desk over its own start, gripper open or closed; hand at the
usual start height with the gripper closed). Objects, goal and oracle are untouched.

Why: in chains of five goals the second subtask starts wherever the first left the hand, often low, while every
single-task case starts with the hand about 0.26 m up (results/state_fourth_session/NOTES.md, fifth session). Usage:

    .venv/bin/python benchmarks/start_pose_probe.py \
        outputs/reproduce/state/train/gcbc/checkpoints/006000/pretrained_model --task push_red_button --cases 20
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np
import torch
from lerobot.utils.random_utils import set_seed

from lerobot_lfp.envs.scene import top_down_quat
from lerobot_lfp.envs.tasks import snapshot
from lerobot_lfp.evaluation.runner import load_policy, rollout_success, task_rollout_env


def move_arm(env, z: float | None, width: float) -> None:
    """Put the hand at height `z` over its current xy (None: where it is) with the fingers `width` apart, at rest."""
    scene, data, controller = env.scene, env.scene.data, env.controller
    q = scene.joint_command.copy()
    if z is not None:
        s = scene.observation_state()
        q = controller.solve(np.array([s[0], s[1], z]), top_down_quat(0.0), q, iterations=60)
    data.qpos[scene.arm_qpos] = q
    data.qpos[scene.finger_qpos] = width / 2
    data.qvel[:] = 0
    scene.joint_command[:] = q
    data.ctrl[scene.arm_ctrl] = q
    data.ctrl[scene.finger_ctrl] = width / 2
    mujoco.mj_forward(scene.model, data)
    for _ in range(8):  # let the fingers settle
        mujoco.mj_step(scene.model, data, controller.substeps)
        scene.update_lights()
    data.qvel[:] = 0
    mujoco.mj_forward(scene.model, data)
    controller.reset()
    env._start = snapshot(scene)  # the oracle judges against the moved start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--task", default="push_red_button")
    ap.add_argument("--cases", type=int, default=20)
    ap.add_argument("--split", default="test")
    ap.add_argument("--low-z", type=float, default=0.10)
    args = ap.parse_args()
    torch.set_num_threads(1)
    loaded = load_policy(args.checkpoint, device="cpu")
    cfg, venv, env_pre, env_post = task_rollout_env(loaded, args.task, 1, args.split)
    env = venv.envs[0].unwrapped
    variants = {"as the case starts": None, f"hand at z={args.low_z:g}, gripper open": (args.low_z, 0.08),
                "hand where it starts, gripper closed": (None, 0.0), f"hand at z={args.low_z:g}, gripper closed":
                (args.low_z, 0.0)}
    print(f"| start ({args.task}, {args.cases} {args.split} cases) | success |\n|---|---|")
    for name, change in variants.items():
        wins = 0
        for seed in range(args.cases):
            set_seed(0)
            loaded.policy.reset()
            obs, _ = venv.reset(seed=[seed])
            if change is not None:
                move_arm(env, *change)
                o = env._observation()
                goal = o["robot_state"]["goal_state"][None]
                obs = {"agent_pos": o["agent_pos"][None], "robot_state": {"goal_state": goal}}
            wins += rollout_success(loaded, venv, obs, env_pre, env_post, cfg.episode_length)
        print(f"| {name} | {wins}/{args.cases} |", flush=True)


if __name__ == "__main__":
    main()
