"""Learning benchmark: validation success per CPU-minute at a few fixed small budgets, so a change that breaks
learning shows in one run.

* `bc` on 100 demos of grasp_lift, validated on 20 grasp_lift cases;
* `gcbc` and `lmp` on 60 minutes of play, validated on 2 cases of each of the 18 tasks.

Every row trains from scratch with the policy type's defaults (one thread, in this process, with
`benchmarks/recipe_trials.py`'s loop: the same policy, processors and windows as `lerobot-lfp train`),
on validation cases only. Writes `results/learning/bench.json` and docs/benchmarks.md's `learning` table.

    .venv/bin/python benchmarks/bench_learning.py            # about 30 minutes on one core
    .venv/bin/python benchmarks/bench_learning.py --quick    # the smallest budget of each
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from readme_tables import update_block  # noqa: E402
from recipe_trials import build, simulate, train, validate  # noqa: E402

ROWS = [  # (policy, data, steps, validation tasks, cases per task)
    ("bc", "grasp_lift", 500, ["grasp_lift"], 20),
    ("bc", "grasp_lift", 2000, ["grasp_lift"], 20),
    ("gcbc", "play", 1000, "all", 2),
    ("gcbc", "play", 3000, "all", 2),
    ("lmp", "play", 1000, "all", 2),
    ("lmp", "play", 3000, "all", 2),
]


def batch_size(policy: str) -> int:
    """Each type's training batch, the study's (`state` preset): the play policies train one step of each window,
    256 windows a step; bc 64."""
    from lerobot_lfp.study.presets import get_preset

    return get_preset("state").batch_of(policy)


def run_row(policy: str, data: str, steps: int, tasks, cases: int, seed: int = 0) -> dict:
    import torch

    from lerobot_lfp.envs.tasks import TASKS

    torch.manual_seed(seed)
    np.random.seed(seed)
    on_play = data == "play"
    states, actions = simulate("play", 60, seed) if on_play else simulate("demo", 100, seed, data)
    _, pol, pre, post, windows = build(policy, {}, states, actions, None if on_play else data)
    t0 = time.process_time()
    batch = batch_size(policy)
    train(pol, pre, windows, steps, batch, seed)
    cpu_min = (time.process_time() - t0) / 60
    task_list = list(TASKS) if tasks == "all" else tasks
    success = validate(pol, pre, post, task_list, cases, seed)
    return {"policy": policy, "data": "60 min of play" if on_play else f"100 demos of {data}", "steps": steps,
            "batch_size": batch,
            "train_cpu_minutes": round(cpu_min, 2), "val_success": round(success["average"], 4),
            "val_episodes": cases * len(task_list),
            "success_per_cpu_minute": round(success["average"] / max(cpu_min, 1e-9), 4)}


def table(rows: list[dict]) -> str:
    lines = ["| policy | data | optimizer steps | batch | training CPU-min | validation success "
             "| success per CPU-min |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| `{r['policy']}` | {r['data']} | {r['steps']:,} | {r.get('batch_size', 64)} | "
                     f"{r['train_cpu_minutes']:.1f} | "
                     f"{100 * r['val_success']:.1f}% of {r['val_episodes']} "
                     f"| {100 * r['success_per_cpu_minute']:.1f}% |")
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="only the smallest budget of each policy")
    p.add_argument("--out", type=Path, default=Path("results/learning/bench.json"))
    p.add_argument("--readme", type=Path, default=Path("docs/benchmarks.md"))
    a = p.parse_args()
    import torch

    torch.set_num_threads(1)
    rows = ROWS if not a.quick else [r for i, r in enumerate(ROWS) if i % 2 == 0]
    results = []
    for row in rows:
        results.append(run_row(*row))
        print(json.dumps(results[-1]), flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps({"rows": results, "command": " ".join(sys.argv)}, indent=2) + "\n")
    if not a.quick:
        update_block(a.readme, "learning", table(results))
    print(table(results))


if __name__ == "__main__":
    main()
