"""What a policy does on the shelf's seeded cases, phase by phase: where put_in_shelf and pull_out_of_shelf fail.

Per case: success, steps; the step the gripper first closes and the hand's distance from the block then; whether
the block was ever held, lifted (1 cm), carried into the shelf's box (put) or out of it (pull) while held; the
step it was last released and where it was then (in the shelf, on the desk, neither: in the air or on the shelf's
edge); the block's final distance from the goal's block position; how often the gripper command flipped. It
separates a grasp that never holds, a carry that stops short, a release in the wrong place and a block that rests
where the oracle does not count it. Usage:

    .venv/bin/python benchmarks/shelf_trace.py <checkpoint>/pretrained_model --task put_in_shelf --cases 8
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from trace_rollout import GripCommands, Rollouts, trace_arguments

from lerobot_lfp.envs.scene import STATE_INDEX
from lerobot_lfp.envs.tasks import snapshot

BLOCK_XYZ = [STATE_INDEX[f"block_{c}"] for c in "xyz"]


@dataclass
class CaseTrace:
    """What one case's rollout did, filled in step by step."""

    grip: GripCommands = field(default_factory=GripCommands)
    close_dist: float | None = None
    held: bool = False
    lifted: bool = False
    crossed: bool = False  # carried into the shelf (put) or out of it (pull) while held
    release_step: int | None = None
    release_where: str | None = None
    was_held: bool = False
    last: object = None  # the block's facts after the last step that did not end the episode


def where(block) -> str:
    return "shelf" if block.in_shelf else "desk" if block.on_desk else "neither"


def main() -> None:
    args = trace_arguments(__doc__, ("put_in_shelf", "pull_out_of_shelf"))
    ro = Rollouts.open(args.checkpoint, args.task, args.split, args.plan_sampling)
    scene = ro.scene
    wins, rows = 0, []
    for seed in range(args.cases):
        obs = ro.reset(seed, args.torch_seed)
        start = snapshot(scene)
        goal_xyz = np.asarray(obs["robot_state"]["goal_state"][0])[BLOCK_XYZ]
        t = CaseTrace()

        def on_action(step: int, action: np.ndarray, t=t) -> None:
            if t.grip.see(step, action):
                t.close_dist = float(np.linalg.norm(scene.tcp_pos - scene.block_pos))

        def on_step(step: int, t=t, start=start) -> None:
            now = snapshot(scene)
            held = now.block.held
            t.held |= held
            t.lifted |= held and now.block.pos[2] - start.block.pos[2] > 0.01
            if held and now.block.in_shelf != start.block.in_shelf:
                t.crossed = True
            if t.was_held and not held:
                t.release_step, t.release_where = step, where(now.block)
            t.was_held, t.last = held, now.block

        win, steps = ro.run(obs, on_action, on_step)
        wins += win
        # (the step that ends an episode resets the vector env's scene: the last one seen is the step before)
        goal_dist = None if t.last is None else float(np.linalg.norm(t.last.pos - goal_xyz))
        rows.append((win, t.held, t.lifted, t.crossed))
        print(f"case {seed}: success={win} steps={steps} start={where(start.block)} first_close={t.grip.first_close} "
              f"dist_at_close={None if t.close_dist is None else round(t.close_dist, 3)} held={t.held} "
              f"lifted={t.lifted} carried_across={t.crossed} last_release={t.release_step} "
              f"released_in={t.release_where} end={None if t.last is None else where(t.last)} "
              f"end_dist_to_goal={None if goal_dist is None else round(goal_dist, 3)} grip_flips={t.grip.flips}",
              flush=True)
    rows = np.array(rows, dtype=float)
    print(f"{args.task}: {wins}/{args.cases} {args.split} cases solved; held {int(rows[:, 1].sum())}, lifted "
          f"{int(rows[:, 2].sum())}, carried across {int(rows[:, 3].sum())}")


if __name__ == "__main__":
    main()
