"""Optimizer steps per second of gcbc and lmp on 200-frame scene-change windows, with and without the loss on
drawn steps (`loss_steps`) and strided plan recognition (`recognition_stride`), against the 16-32 frame windows.
One thread, batch 64, 60 min of play (recipe_trials' cached simulation). A ratio to read within one run: the
machine is shared.

    .venv/bin/python benchmarks/window_speed.py --steps 30
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from recipe_trials import build, simulate, train  # noqa: E402

LONG = {"window_sampling": "scene_change", "kappa_high": 200}
CASES = [
    ("gcbc", "16-32 frames, every step", {"window_sampling": "uniform", "kappa_high": 32, "loss_steps": 0}),
    ("gcbc", "scene-change, every step", {**LONG, "loss_steps": 0}),
    ("gcbc", "scene-change, loss_steps=16", {**LONG, "loss_steps": 16}),
    ("lmp", "16-32 frames, every step", {"window_sampling": "uniform", "kappa_high": 32, "loss_steps": 0,
                                          "recognition_stride": 1}),
    ("lmp", "scene-change, loss_steps=16, stride 1", {**LONG, "loss_steps": 16, "recognition_stride": 1}),
    ("lmp", "scene-change, loss_steps=16, stride 4", {**LONG, "loss_steps": 16, "recognition_stride": 4}),
]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=30)
    a = p.parse_args()
    import torch

    torch.set_num_threads(1)
    states, actions = simulate("play", 60, 0)
    print("| policy | windows | optimizer steps/s |\n|---|---|---|")
    for policy, label, overrides in CASES:
        _, net, pre, _, windows = build(policy, overrides, states, actions, None)
        t0 = time.perf_counter()
        train(net, pre, windows, a.steps, 64, 0, log_every=10**9)
        print(f"| {policy} | {label} | {a.steps / (time.perf_counter() - t0):.1f} |", flush=True)


if __name__ == "__main__":
    main()
