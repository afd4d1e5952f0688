"""The playground's measured tables: the oracle definitions, the scripted expert's success per task
(20 seeds each), and how often each task's oracle fires in one hour of play.

    .venv/bin/python benchmarks/playground_report.py [--seeds 20] [--play-minutes 60] [--out results/playground]

Writes `tasks.md` (definitions), `expert_success.json` / `.md` and `play_events.json` / `.md`.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: it picks its GL backend then

import numpy as np  # noqa: E402
from readme_tables import update_block  # noqa: E402  (benchmarks/ is on sys.path when run as a script)

from lerobot_lfp.envs.controller import EndEffectorController  # noqa: E402
from lerobot_lfp.envs.initial_state import apply_scene, sample_scene  # noqa: E402
from lerobot_lfp.envs.play_agent import play_event_counts  # noqa: E402
from lerobot_lfp.envs.scene import Scene  # noqa: E402
from lerobot_lfp.envs.tasks import TASK_TABLE, TASKS  # noqa: E402
from lerobot_lfp.envs.test_cases import run_expert  # noqa: E402


def tasks_markdown() -> str:
    rows = ["| task | success when (start state vs. now) |", "|---|---|"]
    rows += [f"| `{t.name}` | {t.definition} |" for t in TASK_TABLE]
    return "\n".join(rows) + "\n"


def expert_success(seeds: int) -> dict:
    scene = Scene()
    controller = EndEffectorController(scene)
    out = {}
    for task in TASKS:
        wins, steps = 0, []
        for seed in range(seeds):
            rng = np.random.default_rng(seed)
            apply_scene(scene, controller, sample_scene(rng, task), rng)
            controller.reset()
            ok, actions = run_expert(scene, controller, task, rng)
            wins += ok
            if ok:
                steps.append(len(actions))
        mean_steps = round(float(np.mean(steps)), 1) if steps else None
        out[task] = {"successes": wins, "seeds": seeds, "mean_steps": mean_steps}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--play-minutes", type=float, default=60.0)
    parser.add_argument("--out", type=Path, default=Path("results/playground"))
    parser.add_argument("--readme", type=Path, default=Path("docs/playground.md"), help="page whose tables to update")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "tasks.md").write_text(tasks_markdown())
    update_block(args.readme, "tasks", tasks_markdown())

    t0 = time.perf_counter()
    success = expert_success(args.seeds)
    (args.out / "expert_success.json").write_text(json.dumps(success, indent=2) + "\n")
    lines = ["| task | expert success | mean steps (30 Hz) |", "|---|---|---|"]
    lines += [f"| `{t}` | {v['successes']}/{v['seeds']} | {v['mean_steps']} |" for t, v in success.items()]
    total = sum(v["successes"] for v in success.values())
    lines.append(f"| **all** | {total}/{args.seeds * len(TASKS)} ({100 * total / (args.seeds * len(TASKS)):.1f}%) | |")
    (args.out / "expert_success.md").write_text("\n".join(lines) + "\n")
    update_block(args.readme, "expert", "\n".join(lines))
    print("\n".join(lines), f"\n({time.perf_counter() - t0:.0f} s)")

    t0 = time.perf_counter()
    events, behaviours = play_event_counts(args.play_minutes, seed=0)
    per_hour = 60.0 / args.play_minutes
    play = {"minutes": args.play_minutes, "events_per_hour": {t: round(events[t] * per_hour, 1) for t in TASKS},
            "behaviours_attempted_per_hour": {k: round(v * per_hour, 1) for k, v in sorted(behaviours.items())},
            "wall_s": round(time.perf_counter() - t0, 1)}
    (args.out / "play_events.json").write_text(json.dumps(play, indent=2) + "\n")
    lines = ["| task | oracle events per hour of play |", "|---|---|"]
    lines += [f"| `{t}` | {play['events_per_hour'][t]:g} |" for t in TASKS]
    (args.out / "play_events.md").write_text("\n".join(lines) + "\n")
    update_block(args.readme, "play", "\n".join(lines))
    print("\n".join(lines), f"\n({play['wall_s']} s)")


if __name__ == "__main__":
    main()
