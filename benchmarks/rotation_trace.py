"""What a policy does on a rotation's seeded cases, phase by phase, against the expert's grasp.

Per case: success, steps; the hand's yaw at the start against the expert's grasp yaw (a close between the two: a
turn not finished, or one made towards the goal's yaw); the step the gripper first closes, the hand's yaw then
against the expert's grasp yaw (`expert.rotate_grasp_yaw` from the case's start: the fingers must close across the
block's short sides), the hand's distance from the block then; whether the block was ever held and lifted; the most
it turned (signed, degrees; the oracle wants > 60 in the task's direction with the tilt changed < 30) and the tilt's
change at that moment, and the most it turned while the tilt was within the oracle's bound; how often the gripper
command flipped. It separates a grasp that never closes or closes crooked from a turn that is too small or tips the
block. Usage:

    .venv/bin/python benchmarks/rotation_trace.py <checkpoint>/pretrained_model --task rotate_right --cases 8
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from trace_rollout import GripCommands, Rollouts, trace_arguments

from lerobot_lfp.envs.expert import rotate_grasp_yaw
from lerobot_lfp.envs.tasks import ROTATE_MAX_TILT, snapshot, yaw_change
from lerobot_lfp.envs.test_cases import current_yaw


@dataclass
class CaseTrace:
    """What one case's rollout did, filled in step by step."""

    grip: GripCommands = field(default_factory=GripCommands)
    close_yaw: float | None = None
    close_dist: float | None = None
    held: bool = False
    lifted: bool = False
    turned: float = 0.0
    tilt_then: float = 0.0
    level: float = 0.0


def wrapped_degrees(a: float) -> float:
    return float((np.degrees(a) + 180.0) % 360.0 - 180.0)


def main() -> None:
    args = trace_arguments(__doc__, ("rotate_right", "rotate_left"))
    sign = 1.0 if args.task == "rotate_left" else -1.0
    ro = Rollouts.open(args.checkpoint, args.task, args.split, args.plan_sampling)
    scene = ro.scene
    wins, rows = 0, []
    for seed in range(args.cases):
        obs = ro.reset(seed, args.torch_seed)
        start = snapshot(scene)
        expert_yaw = rotate_grasp_yaw(scene, sign)
        start_off = wrapped_degrees(current_yaw(scene) - expert_yaw)
        t = CaseTrace()

        def on_action(step: int, action: np.ndarray, t=t) -> None:
            if t.grip.see(step, action):
                t.close_yaw = current_yaw(scene)
                t.close_dist = float(np.linalg.norm(scene.tcp_pos[:2] - scene.block_pos[:2]))

        def on_step(_step: int, t=t, start=start) -> None:
            now = snapshot(scene)
            t.held |= now.block.held
            t.lifted |= now.block.held and now.block.pos[2] - start.block.pos[2] > 0.01
            change = sign * yaw_change(start.block, now.block)
            tilt = abs(now.block.tilt - start.block.tilt)
            if change > t.turned:
                t.turned, t.tilt_then = change, tilt
            if tilt < ROTATE_MAX_TILT:
                t.level = max(t.level, change)

        win, steps = ro.run(obs, on_action, on_step)
        wins += win
        off = None if t.close_yaw is None else wrapped_degrees(t.close_yaw - expert_yaw)
        rows.append((win, t.held, t.lifted, t.turned))
        print(f"case {seed}: success={win} steps={steps} block_tilt={start.block.tilt:.0f} "
              f"start_yaw_off_expert={start_off:.1f} first_close={t.grip.first_close} "
              f"yaw_off_expert={None if off is None else round(off, 1)} dist_at_close="
              f"{None if t.close_dist is None else round(t.close_dist, 3)} held={t.held} lifted={t.lifted} "
              f"max_turn={t.turned:.0f} tilt_change_then={t.tilt_then:.0f} max_level_turn={t.level:.0f} "
              f"grip_flips={t.grip.flips}", flush=True)
    rows = np.array(rows, dtype=float)
    print(f"{args.task}: {wins}/{args.cases} {args.split} cases solved; held {int(rows[:, 1].sum())}, lifted "
          f"{int(rows[:, 2].sum())}, mean max turn {rows[:, 3].mean():.0f} deg")


if __name__ == "__main__":
    main()
