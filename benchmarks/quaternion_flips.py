"""How often the state's quaternions change sign where the rotation does not (q and -q are one rotation).

The playground signs the block's quaternion with w >= 0 and the hand's against the top-down grasp, so a block turned
past a half turn about the vertical flips every component. Prints, for each rotation task, the seeded cases whose
goal's block quaternion points the other way from the start's (goal - state then reads as the long way round);
given a play dataset, the sign flips between consecutive frames of one episode; given rotation_trace.py outputs,
how many of their flipped and other cases were solved. Usage:

    .venv/bin/python benchmarks/quaternion_flips.py [--cases 16] [--split val] [--play-root <data/play>] \
        [--traces <rotation_trace output> ...]
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from recipe_trials import recorded_episodes

from lerobot_lfp.envs.playground_env import PlaygroundEnv
from lerobot_lfp.envs.scene import STATE_INDEX

QUATERNIONS = {"block": STATE_INDEX["block_qw"], "hand": STATE_INDEX["ee_qw"]}
ROTATIONS = ("rotate_left", "rotate_right")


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
    """Frames of the dataset and, per quaternion, its sign flips between consecutive frames of one episode."""
    states, _ = recorded_episodes(root)
    out = {"frames": sum(len(s) for s in states)}
    for name, i in QUATERNIONS.items():
        out[f"{name} sign flips"] = int(sum(((s[1:, i:i + 4] * s[:-1, i:i + 4]).sum(1) < 0).sum() for s in states))
    return out


def trace_outcomes(path: Path) -> list[tuple[str, int, bool]]:
    """(task, case, success) of each case in a rotation_trace.py output (one or more tasks, each ending in its
    summary line)."""
    out, pending = [], []
    for line in path.read_text().splitlines():
        if m := re.match(r"case (\d+): success=(True|False)", line):
            pending.append((int(m.group(1)), m.group(2) == "True"))
        elif m := re.match(r"(rotate_left|rotate_right): \d+/\d+", line):
            out += [(m.group(1), case, win) for case, win in pending]
            pending = []
    if pending:
        raise ValueError(f"{path}: {len(pending)} cases after the last summary line (not a whole rotation_trace "
                         "output)")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=16)
    ap.add_argument("--split", default="val")
    ap.add_argument("--play-root", type=Path, default=None)
    ap.add_argument("--traces", type=Path, nargs="*", default=[],
                    help="rotation_trace.py outputs on the same split, cases 0..--cases - 1")
    args = ap.parse_args()
    flipped = {task: flipped_goal_cases(task, args.cases, args.split) for task in ROTATIONS}
    for task, cases in flipped.items():
        print(f"{task}: goal's block quaternion flipped in {len(cases)} of {args.cases} {args.split} cases: {cases}")
    if args.play_root is not None:
        print(f"play {args.play_root}: {play_flips(args.play_root)}")
    if args.traces:
        tally = {True: [0, 0], False: [0, 0]}  # flipped? -> [solved, cases]
        for path in args.traces:
            for task, case, win in trace_outcomes(path):
                if case >= args.cases:
                    raise ValueError(f"{path}: case {case} is beyond --cases {args.cases}")
                counts = tally[case in flipped[task]]
                counts[0] += win
                counts[1] += 1
        print(f"{len(args.traces)} trace files: flipped cases solved {tally[True][0]} of {tally[True][1]}, "
              f"the others {tally[False][0]} of {tally[False][1]}")


if __name__ == "__main__":
    main()
