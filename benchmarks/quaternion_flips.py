"""How often the state's quaternions change sign where the rotation does not (q and -q are one rotation).

The playground signs the block's quaternion with w >= 0 and the hand's against the top-down grasp, so a block turned
past a half turn about the vertical flips every component. Prints, for each rotation task, the seeded cases whose
goal's block quaternion points the other way from the start's (goal - state then reads as the long way round), and,
given a play dataset, the sign flips between consecutive frames of one episode. Usage:

    .venv/bin/python benchmarks/quaternion_flips.py [--cases 16] [--split val] [--play-root <data/play>]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lerobot_lfp.envs.playground_env import PlaygroundEnv
from lerobot_lfp.envs.scene import STATE_INDEX

QUATERNIONS = {"block": STATE_INDEX["block_qw"], "hand": STATE_INDEX["ee_qw"]}


def flipped_goal_cases(task: str, cases: int, split: str) -> list[int]:
    """The cases of `task` whose goal's block quaternion has a negative dot product with the start's."""
    env = PlaygroundEnv(task=task, split=split, cameras=[])
    i = QUATERNIONS["block"]
    flipped = []
    for seed in range(cases):
        obs, _ = env.reset(seed=seed)
        if float(obs["agent_pos"][i:i + 4] @ obs["robot_state"]["goal_state"][i:i + 4]) < 0:
            flipped.append(seed)
    env.close()
    return flipped


def play_flips(root: Path) -> dict[str, int]:
    import pandas as pd

    files = sorted((root / "data").glob("*/*.parquet"))
    if not files:
        raise FileNotFoundError(f"no parquet files under {root / 'data'}: expected a LeRobot dataset root")
    df = pd.concat([pd.read_parquet(f, columns=["observation.state", "episode_index"]) for f in files])
    state, episode = np.stack(df["observation.state"].values), df["episode_index"].to_numpy()
    same = episode[1:] == episode[:-1]
    out = {"frames": len(state)}
    for name, i in QUATERNIONS.items():
        q = state[:, i:i + 4]
        out[f"{name} sign flips"] = int((((q[1:] * q[:-1]).sum(1) < 0) & same).sum())
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=16)
    ap.add_argument("--split", default="val")
    ap.add_argument("--play-root", type=Path, default=None)
    args = ap.parse_args()
    for task in ("rotate_left", "rotate_right"):
        flipped = flipped_goal_cases(task, args.cases, args.split)
        print(f"{task}: goal's block quaternion flipped in {len(flipped)} of {args.cases} {args.split} cases: "
              f"{flipped}")
    if args.play_root is not None:
        print(f"play {args.play_root}: {play_flips(args.play_root)}")


if __name__ == "__main__":
    main()
