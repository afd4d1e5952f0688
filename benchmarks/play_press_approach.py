"""How play reaches the buttons: for the frames up to 88 before each light toggle (where a scene-change window with
that toggle as its goal starts), the share whose next command holds the hand still, by the hand's height and its
horizontal distance from the button; and the hand's height when each play behaviour begins.

Why: the play policies stop short of the buttons with the hand low (benchmarks/button_trace.py, tenth session).
This checks explanations against the data: pauses before presses (a memoryless policy can copy a pause forever),
presses that never start from a low hand, and whether play ever shows the hand where the policies stop (beside a
cap, fingertips below its top). Usage:

    .venv/bin/python benchmarks/play_press_approach.py outputs/reproduce/state9/data/play [--behaviour-minutes 15]
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

BUTTON_X = {"red": 0.36, "green": 0.45, "blue": 0.54}
BUTTON_Y = -0.30
STILL = 0.002  # m: a command this close to the hand holds it still
LOOKBACK = 88  # frames: the scene-change windows' mean horizon (results/recipe/README.md)


def press_approach(root: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from lerobot_lfp.data.frames import read_frames
    from lerobot_lfp.envs.scene import STATE_INDEX

    meta = LeRobotDatasetMetadata("local/play", root=root)
    state, action, _ = read_frames(root, meta)
    episode = np.zeros(len(state), int)
    for i, (a, b) in enumerate(zip(meta.episodes["dataset_from_index"], meta.episodes["dataset_to_index"],
                                   strict=True)):
        episode[a:b] = i
    hand, still = state[:, :3], np.linalg.norm(action[:, :3] - state[:, :3], axis=1) < STILL
    rows = []
    for color, x in BUTTON_X.items():
        light = state[:, STATE_INDEX[f"light_{color}"]]
        toggled = np.abs(np.diff(light)) > 0.5
        for t in np.where(toggled & (episode[1:] == episode[:-1]))[0] + 1:
            for k in range(1, LOOKBACK + 1):
                i = t - k
                if i < 0 or episode[i] != episode[t] or toggled[i : t - 1].any():
                    break  # another episode, or another toggle of this light in between
                rows.append((hand[i, 2], np.linalg.norm(hand[i, :2] - [x, BUTTON_Y]), still[i]))
    print("Play frames by the hand's horizontal distance from each button, and how many have the fingertips below the "
          "cap's top (hand z < 0.045 m; the tips sit 2 cm below the hand, the cap's top at 0.024 m)\n")
    print("| button | distance | frames | hand z < 0.045 m | hand z < 0.06 m |\n|---|---|---|---|---|")
    for color, x in BUTTON_X.items():
        d = np.linalg.norm(hand[:, :2] - [x, BUTTON_Y], axis=1)
        for d0, d1 in ((0, 0.02), (0.02, 0.04), (0.04, 0.07), (0.07, 0.12)):
            m = (d >= d0) & (d < d1)
            print(f"| {color} | {d0:.2f}-{d1:.2f} m | {int(m.sum())} | {int((m & (hand[:, 2] < 0.045)).sum())} | "
                  f"{int((m & (hand[:, 2] < 0.06)).sum())} |")
    print()
    r = np.array(rows)
    print(f"{len(r)} frames before play's light toggles; next command holds the hand still in {r[:, 2].mean():.1%} "
          f"(all play frames: {still.mean():.1%})\n")
    print("| hand z | distance from the button | frames | still |\n|---|---|---|---|")
    for z0, z1 in ((0, 0.08), (0.08, 0.15), (0.15, 0.4)):
        for d0, d1 in ((0, 0.04), (0.04, 0.1), (0.1, 0.2), (0.2, 1.0)):
            m = (r[:, 0] >= z0) & (r[:, 0] < z1) & (r[:, 1] >= d0) & (r[:, 1] < d1)
            if m.any():
                print(f"| {z0:.2f}-{z1:.2f} m | {d0:.2f}-{d1:.2f} m | {int(m.sum())} | {r[m, 2].mean():.1%} |")


def behaviour_start_heights(minutes: float, sessions: int = 3) -> None:
    import lerobot_lfp.envs.play_agent as play_agent
    from lerobot_lfp.envs.controller import EndEffectorController
    from lerobot_lfp.envs.initial_state import apply_scene, sample_scene
    from lerobot_lfp.envs.scene import Scene

    starts: dict[str, list[float]] = defaultdict(list)
    plan = play_agent.behaviour_plan

    def recording(name, scene, rng, style):
        starts[name].append(float(scene.tcp_pos[2]))
        return plan(name, scene, rng, style)

    play_agent.behaviour_plan = recording
    try:
        for seed in range(sessions):
            scene = Scene()
            controller = EndEffectorController(scene)
            rng = np.random.default_rng(seed)
            apply_scene(scene, controller, sample_scene(rng), rng)
            controller.reset()
            stream = play_agent.PlayAgent(scene, controller, rng).actions()
            for _ in range(int(minutes * 60 * 30 / sessions)):
                controller.step(next(stream))
    finally:
        play_agent.behaviour_plan = plan
    print(f"\nHand height when each behaviour begins ({minutes:g} min of play, {sessions} sessions)\n\n"
          "| behaviour | n | below 0.15 m | z quartiles (m) |\n|---|---|---|---|")
    for name in sorted(starts):
        z = np.array(starts[name])
        print(f"| {name} | {len(z)} | {np.mean(z < 0.15):.0%} | {np.percentile(z, [25, 50, 75]).round(3).tolist()} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("play_root", type=Path)
    ap.add_argument("--behaviour-minutes", type=float, default=15.0)
    args = ap.parse_args()
    press_approach(args.play_root)
    behaviour_start_heights(args.behaviour_minutes)


if __name__ == "__main__":
    main()
