"""Are a test case's goal arm joints inside play's range? For each validation goal of a few tasks, play's frames with
the hand within `--radius` of the goal's hand, and how close the nearest of them comes to the goal's 7 joint angles.

A goal whose joints play never shows with the hand there (the elbow drifting in long play) would be out of the
policies' training distribution; results/recipe/README.md (seventh session) found it is not.

    .venv/bin/python benchmarks/goal_joint_probe.py outputs/reproduce/state/data/play
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lerobot_lfp.data.frames import read_frames
from lerobot_lfp.envs.controller import EndEffectorController
from lerobot_lfp.envs.scene import STATE_INDEX, Scene
from lerobot_lfp.envs.test_cases import make_test_case

JOINTS = slice(STATE_INDEX["joint1_pos"], STATE_INDEX["joint7_pos"] + 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("play_root")
    ap.add_argument("--tasks", default="push_red_button,push_green_button,open_drawer,rotate_left")
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--radius", type=float, default=0.015)
    args = ap.parse_args()
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    root = Path(args.play_root)
    state, _, _ = read_frames(root, LeRobotDatasetMetadata("local/play", root=root))
    state = np.asarray(state)
    scene = Scene()
    controller = EndEffectorController(scene)
    for task in args.tasks.split(","):
        near_counts, nearest = [], []
        for i in range(args.cases):
            goal = make_test_case(scene, controller, task, i, "val").goal_state
            near = np.linalg.norm(state[:, :3] - goal[:3], axis=1) < args.radius
            near_counts.append(int(near.sum()))
            if near.any():
                nearest.append(float(np.min(np.linalg.norm(state[near][:, JOINTS] - goal[JOINTS], axis=1))))
        print(f"{task}: play frames with the hand near the goal's {near_counts}; nearest joints (rad) "
              f"{np.round(nearest, 3).tolist()}", flush=True)


if __name__ == "__main__":
    main()
