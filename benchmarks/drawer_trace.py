"""What a policy does on the drawer's seeded cases: where open_drawer and close_drawer fail.

Per case: success, steps; the drawer's start, goal and the furthest and last position it reached; the step the
gripper first closes and the hand's distance from the handle then; how far the hand stayed from the handle at its
nearest; the hand's position at the end; how often the gripper command flipped. It separates a hand that never
reaches the handle, a grasp that slips (closed at the handle, drawer unmoved) and a pull that stops short. Usage:

    .venv/bin/python benchmarks/drawer_trace.py <checkpoint>/pretrained_model --task open_drawer --cases 8
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from trace_rollout import GripCommands, Rollouts, trace_arguments

from lerobot_lfp.envs.scene import STATE_INDEX


@dataclass
class CaseTrace:
    """What one case's rollout did, filled in step by step."""

    grip: GripCommands = field(default_factory=GripCommands)
    close_dist: float | None = None
    nearest: float = float("inf")
    furthest: float = -float("inf")
    lowest_drawer: float = float("inf")
    last_drawer: float | None = None
    last_hand: np.ndarray | None = None


def handle_distance(scene) -> float:
    return float(np.linalg.norm(scene.tcp_pos - scene.geom_pos(scene.drawer_handle_geom)))


def main() -> None:
    args = trace_arguments(__doc__, ("open_drawer", "close_drawer"))
    ro = Rollouts.open(args.checkpoint, args.task, args.split, args.plan_sampling)
    scene = ro.scene
    wins = 0
    for seed in range(args.cases):
        obs = ro.reset(seed, args.torch_seed)
        start = float(scene.drawer)
        goal = float(np.asarray(obs["robot_state"]["goal_state"][0])[STATE_INDEX["drawer"]])
        t = CaseTrace()

        def on_action(step: int, action: np.ndarray, t=t) -> None:
            if t.grip.see(step, action):
                t.close_dist = handle_distance(scene)

        def on_step(step: int, t=t) -> None:
            t.nearest = min(t.nearest, handle_distance(scene))
            t.furthest = max(t.furthest, float(scene.drawer))
            t.lowest_drawer = min(t.lowest_drawer, float(scene.drawer))
            t.last_drawer, t.last_hand = float(scene.drawer), scene.tcp_pos.copy()

        win, steps = ro.run(obs, on_action, on_step)
        wins += win
        if t.last_drawer is None:  # ended on its first step: no scene of this case was seen after a step
            print(f"case {seed}: success={win} steps={steps}", flush=True)
            continue
        print(f"case {seed}: success={win} steps={steps} drawer start={start:.3f} goal={goal:.3f} "
              f"range=({t.lowest_drawer:.3f}, {t.furthest:.3f}) last={t.last_drawer:.3f} "
              f"first_close={t.grip.first_close} dist_at_close="
              f"{None if t.close_dist is None else round(t.close_dist, 3)} nearest_to_handle={t.nearest:.3f} "
              f"hand_end={np.round(t.last_hand, 3).tolist()} grip_flips={t.grip.flips}", flush=True)
    print(f"{args.task}: {wins}/{args.cases} {args.split} cases solved")


if __name__ == "__main__":
    main()
