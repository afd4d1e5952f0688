"""Where a chain's subtasks are lost: a policy's success on each subtask of a chain case run three ways.

- `chain`: the chain as the env runs it (the scene the policy's previous subtask left, the expert's goal);
- `expert_start`: each subtask started alone from the scene the expert left after the previous one (start and
  goal agree on every part the subtask does not touch, as in the single-task cases);
- `expert_scene_home_arm`: as `expert_start`, but with the arm moved back to the single-task cases' nominal start
  (hand 26 cm above the desk's centre, gripper open): do the scene's parts or the arm's pose cost the subtask?
- `matched_goal`: the chain as the env runs it, but at each new goal the parts the expert left unchanged in that
  subtask (block, door, drawer, buttons) are set to where the policy's scene has them: the goal no longer asks to
  undo the policy's own earlier deviations.

Why (sixteenth session): lmp finishes 71% of its subtasks inside chains against 87.8% of single-task test cases.
If `expert_start` is near the single-task rate and `chain` well below, the scene a policy leaves costs the next
subtask; if `matched_goal` recovers it, the cost is the goal asking to undo the deviations. A diagnostic (the goal
edit uses the expert's states), not a way to evaluate. Usage:

    .venv/bin/python benchmarks/chain_probe.py <checkpoint> --chains 20 [--split val]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch
from lerobot.utils.random_utils import set_seed

from lerobot_lfp.envs.chains import CHAIN_LENGTH, chain_case
from lerobot_lfp.envs.initial_state import ARM_START, place_arm
from lerobot_lfp.envs.scene import STATE_NAMES
from lerobot_lfp.evaluation.runner import load_policy, policy_action, task_rollout_env

OBJECT_PARTS = ("block_", "door", "drawer", "button_")
UNCHANGED_TOLERANCE = 0.005  # metres or quaternion units: below this the expert's subtask left the part as it was
OBJECT_DIMS = np.array([i for i, n in enumerate(STATE_NAMES) if n.startswith(OBJECT_PARTS)])


def set_observation(obs: dict, env) -> dict:
    obs["agent_pos"][0] = env.scene.observation_state()
    obs["robot_state"]["goal_state"][0] = env._goal_state
    return obs


def matched(goal: np.ndarray, previous_goal: np.ndarray, current: np.ndarray) -> np.ndarray:
    """`goal` with the object parts the expert did not change in this subtask taken from the current scene."""
    out = goal.copy()
    keep = OBJECT_DIMS[np.abs(goal[OBJECT_DIMS] - previous_goal[OBJECT_DIMS]) < UNCHANGED_TOLERANCE]
    out[keep] = current[keep]
    return out


def run_chain(loaded, venv, env, env_pre, env_post, seed: int, match_goals: bool) -> list[bool]:
    """The chain as the env runs it: which subtasks finished (a prefix of True)."""
    set_seed(0)
    loaded.policy.reset()
    obs, _ = venv.reset(seed=[seed])
    case = env.chain_case
    done = []
    while len(done) < CHAIN_LENGTH:
        obs, reward, terminated, truncated, _ = venv.step(policy_action(loaded, venv, obs, env_pre, env_post))
        if reward[0] > 0:
            done.append(True)
            if terminated[0]:
                break
            k = env.chain_done
            if match_goals:
                env._goal_state = matched(case.goal_states[k], case.goal_states[k - 1], env.scene.observation_state())
                obs = set_observation(obs, env)
        elif terminated[0] or truncated[0]:
            break
    return done + [False] * (CHAIN_LENGTH - len(done))


def run_from_expert(loaded, venv, env, env_pre, env_post, seed: int, k: int, steps: int, home: bool = False) -> bool:
    """Subtask k of chain `seed` alone, from the scene the expert left after subtask k - 1 (`home`: with the arm
    moved to its nominal start)."""
    set_seed(0)
    loaded.policy.reset()
    obs, _ = venv.reset(seed=[seed])
    case = env.chain_case
    if k > 0:
        env.scene.set_state(case.goal_scenes[k - 1])
        if home:
            place_arm(env.scene, env.controller, ARM_START, 0.0)
        env.controller.reset()
        env.chain_done = k
        env._give_subtask(k)
        obs = set_observation(obs, env)
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = venv.step(policy_action(loaded, venv, obs, env_pre, env_post))
        if reward[0] > 0:
            return True
        if terminated[0] or truncated[0]:
            return False
    return False


def chain_env_of(checkpoint: str, split: str):
    """One policy and a one-env chain rollout of `split` for it (torch on one thread): (loaded, env cfg, vector env,
    its env, env pre- and post-processors)."""
    torch.set_num_threads(1)
    loaded = load_policy(checkpoint, device="cpu")
    cfg, venv, env_pre, env_post = task_rollout_env(loaded, "chain", 1, split)
    return loaded, cfg, venv, venv.envs[0].unwrapped, env_pre, env_post


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--chains", type=int, default=20)
    ap.add_argument("--split", default="val")
    ap.add_argument("--out", default=None, help="write the per-chain rows here (JSON)")
    args = ap.parse_args()
    loaded, cfg, venv, env, env_pre, env_post = chain_env_of(args.checkpoint, args.split)
    rows = []
    for seed in range(args.chains):
        chain = run_chain(loaded, venv, env, env_pre, env_post, seed, False)
        matched_goal = run_chain(loaded, venv, env, env_pre, env_post, seed, True)
        expert = [run_from_expert(loaded, venv, env, env_pre, env_post, seed, k, cfg.episode_length)
                  for k in range(CHAIN_LENGTH)]
        home = [run_from_expert(loaded, venv, env, env_pre, env_post, seed, k, cfg.episode_length, home=True)
                for k in range(CHAIN_LENGTH)]
        rows.append({"seed": seed, "tasks": list(chain_case(seed, args.split).tasks),  # not env.chain_case: autoreset
                     "chain": chain,
                     "matched_goal": matched_goal, "expert_start": expert,
                     "expert_scene_home_arm": home})
        print(json.dumps(rows[-1]), flush=True)
    venv.close()
    print("\n| run | average length | subtasks done / attempted |\n|---|---|---|")
    for mode in ("chain", "matched_goal"):
        lengths = [sum(r[mode]) for r in rows]
        attempted = sum(min(n + 1, CHAIN_LENGTH) for n in lengths)
        share = 100 * sum(lengths) / attempted
        print(f"| {mode} | {np.mean(lengths):.2f} | {sum(lengths)} / {attempted} ({share:.0f}%) |")
    total = CHAIN_LENGTH * len(rows)
    for mode in ("expert_start", "expert_scene_home_arm"):
        wins = sum(sum(r[mode]) for r in rows)
        later = sum(sum(r[mode][1:]) for r in rows)
        print(f"| {mode} (each subtask alone) | | {wins} / {total} ({100 * wins / total:.0f}%); subtasks 2-5: "
              f"{later} / {total - len(rows)} ({100 * later / (total - len(rows)):.0f}%) |")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
