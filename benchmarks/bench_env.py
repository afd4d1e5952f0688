"""Speed of the playground on this machine: raw physics, env.step with and without cameras, and one hour
of state-only play generated and written to a LeRobotDataset.

    .venv/bin/python benchmarks/bench_env.py [--play-minutes 60] [--out results/playground/env_speed.json]

Every figure is measured in one run, so their ratios compare like with like on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: it picks its GL backend then

import mujoco  # noqa: E402
from readme_tables import update_block  # noqa: E402  (benchmarks/ is on sys.path when run as a script)

from lerobot_lfp.envs.playground_env import PlaygroundEnv  # noqa: E402

TASKS_FOR_TIMING = ("open_drawer", "grasp_lift", "push_green_button", "put_in_shelf")


def _trajectories(env: PlaygroundEnv) -> list[tuple]:
    """(initial state, expert actions) for a few tasks: realistic contact-rich motion to time."""
    out = []
    for i, task in enumerate(TASKS_FOR_TIMING):
        env.reset(seed=i, options={"task": task})
        out.append((env.test_case.initial, env.test_case.expert_actions, task))
    return out


def time_env_steps(env: PlaygroundEnv, trajectories, seconds: float) -> float:
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for initial, actions, task in trajectories:
            env.reset_to_state(initial, task)
            for a in actions:
                env.step(a)
            n += len(actions)
    return n / (time.perf_counter() - t0)


def time_raw_physics(env: PlaygroundEnv, trajectories, seconds: float) -> float:
    """mj_step alone for one control period (12 substeps), with the controls env.step computed."""
    m, d = env.scene.model, env.scene.data
    recorded = []
    for initial, actions, _ in trajectories:
        env.scene.set_state(initial)
        env.controller.reset()
        ctrls = []
        for a in actions:
            env.controller.apply(a)
            ctrls.append(d.ctrl.copy())
            mujoco.mj_step(m, d, env.controller.substeps)
        recorded.append((initial, ctrls))
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for initial, ctrls in recorded:
            env.scene.set_state(initial)
            for c in ctrls:
                d.ctrl[:] = c
                mujoco.mj_step(m, d, env.controller.substeps)
            n += len(ctrls)
    return n / (time.perf_counter() - t0)


def time_play_collection(minutes: float) -> dict:
    from lerobot_lfp.data.collect import collect, play_specs

    root = Path(tempfile.mkdtemp()) / "play"
    specs = play_specs(minutes, seed=0, episode_minutes=3.0, cameras=(), image_size=128)
    t0 = time.perf_counter()
    summary = collect(specs, root, "bench/play", workers=2, progress=False)
    wall = time.perf_counter() - t0
    size = sum(f.stat().st_size for f in root.rglob("*") if f.is_file())
    shutil.rmtree(root.parent)
    return {"minutes": minutes, "frames": summary["frames"], "wall_s": round(wall, 1),
            "frames_per_s": round(summary["frames"] / wall), "dataset_mb": round(size / 1e6, 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=6.0, help="timing window per measurement")
    parser.add_argument("--play-minutes", type=float, default=60.0)
    parser.add_argument("--out", type=Path, default=Path("results/playground/env_speed.json"))
    parser.add_argument("--readme", type=Path, default=Path("docs/benchmarks.md"),
                        help="page whose speed table to update")
    args = parser.parse_args()

    state_env = PlaygroundEnv(task="all", cameras=())
    trajectories = _trajectories(state_env)
    raw = time_raw_physics(state_env, trajectories, args.seconds)
    state = time_env_steps(state_env, trajectories, args.seconds)
    cam_env = PlaygroundEnv(task="all", image_size=128)
    cams = time_env_steps(cam_env, trajectories, args.seconds)
    cam_env.close()
    play = time_play_collection(args.play_minutes)
    result = {
        "machine": {"cpu_count": os.cpu_count(), "python": platform.python_version(), "mujoco": mujoco.__version__},
        "raw_mj_step_control_steps_per_s": round(raw),
        "env_step_state_only_per_s": round(state),
        "env_step_two_128px_cameras_per_s": round(cams),
        "env_step_over_raw_ratio": round(state / raw, 3),
        "play_state_only_collection": play,
        "targets": {"env_step_state_only_per_s": 1500, "env_step_two_128px_cameras_per_s": 200,
                    "one_hour_play_wall_s": 300},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    update_block(args.readme, "speed", speed_table(result))
    print(json.dumps(result, indent=2))


def speed_table(s: dict) -> str:
    p = s["play_state_only_collection"]
    return f"""| measurement | measured | target |
|---|---|---|
| raw `mj_step`, one 30 Hz control period (12 substeps), one core | {s['raw_mj_step_control_steps_per_s']:,} steps/s | |
| `env.step`, state only, one core (IK + physics + lights + oracle + observation) | \
{s['env_step_state_only_per_s']:,} steps/s | >= 1,500 |
| ratio `env.step` / raw `mj_step` | {s['env_step_over_raw_ratio']} | |
| `env.step` with two 128 px cameras, one core | {s['env_step_two_128px_cameras_per_s']:,} steps/s | >= 200 |
| one hour of state-only play (108,000 frames) generated and written, 2 workers | \
{p['wall_s']} s ({p['frames_per_s']:,} frames/s, {p['dataset_mb']} MB) | <= 300 s |"""


if __name__ == "__main__":
    main()
