"""Where a policy takes the hand on one task's seeded cases, against where the goal has it.

Per case: success, steps, the hand's start, its closest approach to the goal's hand position (distance, step, hand
position and the command the policy gave there) and the last command (position, quaternion, gripper). It separates a
hand that is held back (commands on target, hand short) from one sent to the wrong place (commands short), and shows
turns no press needs (results/recipe/README.md, sixth session). Usage:

    .venv/bin/python benchmarks/reach_trace.py outputs/long/lmp/checkpoints/015000/pretrained_model \
        --task push_red_button --cases 20
"""

from __future__ import annotations

import argparse

import numpy as np
from trace_rollout import Rollouts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--task", default="push_red_button")
    ap.add_argument("--cases", type=int, default=20)
    ap.add_argument("--split", default="test")
    args = ap.parse_args()
    ro = Rollouts.open(args.checkpoint, args.task, args.split)
    wins = 0
    for seed in range(args.cases):
        obs = ro.reset(seed)
        goal = obs["robot_state"]["goal_state"][0][:3].copy()
        hands, commands = [], []

        def on_action(_step: int, action: np.ndarray, hands=hands, commands=commands) -> None:
            hands.append(ro.scene.observation_state()[:3].copy())
            commands.append(action[0].copy())

        win, _ = ro.run(obs, on_action)
        hands, commands = np.array(hands), np.array(commands)
        d = np.linalg.norm(hands - goal, axis=1)
        i = int(d.argmin())
        wins += win
        r = lambda x: np.round(np.asarray(x, dtype=np.float64), 3).tolist()  # noqa: E731
        print(f"case {seed}: success={win} steps={len(hands)} goal_hand={r(goal)} start={r(hands[0])} "
              f"closest={d[i]:.3f} at step {i} hand={r(hands[i])} command={r(commands[i, :3])} "
              f"last_command={r(commands[-1])}",
              flush=True)
    print(f"{args.task}: {wins}/{args.cases} {args.split} cases solved")


if __name__ == "__main__":
    main()
