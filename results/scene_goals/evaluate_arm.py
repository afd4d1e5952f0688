"""One checkpoint on the three kinds of goal of one split: standard cases of the 18 tasks, withdrawn-hand goals of
the 15 tasks that have them, and compound goals (`envs.scene_goals`), as `lerobot-lfp eval --env.goals=...` runs them.

    python results/scene_goals/evaluate_arm.py CHECKPOINT OUT.json --split val --standard 4 --withdrawn 4 --compound 40

`--tasks` evaluates a subset of the tasks, so one arm's cases can run in several processes (`summarize.py` merges an
arm's files).

Cases are seeds 0..n-1 of the split per task (compound: 0..n-1 in all), the policy torch-seeded 0 like the study's.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("out")
    ap.add_argument("--split", default="val", choices=["train", "val", "test"])
    ap.add_argument("--standard", type=int, default=4, help="cases per task (0: skip)")
    ap.add_argument("--withdrawn", type=int, default=4, help="cases per task (0: skip)")
    ap.add_argument("--compound", type=int, default=40, help="cases in all (0: skip)")
    ap.add_argument("--batch-size", type=int, default=10)
    ap.add_argument("--tasks", default=None, help="comma-separated subset of each kind's tasks (default: all)")
    args = ap.parse_args()

    import lerobot_lfp
    from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig
    from lerobot_lfp.evaluation.runner import evaluate, load_policy, tasks_for

    lerobot_lfp.register()
    loaded = load_policy(args.checkpoint)
    out: dict = {"checkpoint": args.checkpoint, "split": args.split}
    # the scene goals first: a run cut short keeps them
    for goals, n in (("withdrawn", args.withdrawn), ("compound", args.compound), ("standard", args.standard)):
        if n < 1:
            continue
        t0 = time.time()
        env = PlaygroundEnvConfig(task="all", split=args.split, goals=goals, cameras=[], episode_length=300)
        tasks = tasks_for(loaded.config, "all", goals)
        if args.tasks and goals != "compound":
            tasks = [t for t in tasks if t in args.tasks.split(",")]
        result = evaluate(loaded, env, tasks, n, seed=0, batch_size=args.batch_size)
        out[goals] = {"report": result["report"], "compound": result.get("compound"), "seconds": time.time() - t0}
        a = result["report"]["average"]
        print(f"{goals}: {100 * a['success']:.1f}% over {a['tasks']} tasks, {a['episodes']} episodes "
              f"({time.time() - t0:.0f} s)", flush=True)
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
