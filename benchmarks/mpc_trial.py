"""Validation trials of a trained `mpc` checkpoint on a set of tasks, with planner / cost overrides; one JSON row per
trial appended to `--rows` (default outputs/mpc/trials.jsonl), from which results/mpc/README.md's table is written.

    .venv/bin/python benchmarks/mpc_trial.py outputs/mpc_state/checkpoints/006000/pretrained_model \
        --tasks doors_drawers_buttons --cases 4 --set num_samples=256 --name samples256

`--set k=v` overrides a field of the checkpoint's config (JSON values: `--set 'cost_weights={"door": 5}'`).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

import lerobot_lfp

lerobot_lfp.register()

from lerobot.configs.policies import PreTrainedConfig  # noqa: E402

from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig  # noqa: E402
from lerobot_lfp.envs.tasks import TASKS  # noqa: E402
from lerobot_lfp.evaluation.runner import evaluate, load_policy  # noqa: E402

# The tasks of mpc's target: with goal states it at least matches GCBC on these (docs/mpc.md).
TASK_SETS = {"doors_drawers_buttons": ["open_sliding", "close_sliding", "open_drawer", "close_drawer",
                                       "push_red_button", "push_green_button", "push_blue_button"],
             "all": list(TASKS)}


def parse_set(items: list[str]) -> dict:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set {item!r}: expected key=value")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--tasks", default="doors_drawers_buttons", help=f"{sorted(TASK_SETS)} or a comma list")
    ap.add_argument("--cases", type=int, default=4)
    ap.add_argument("--split", default="val")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--name", required=True)
    ap.add_argument("--rows", type=Path, default=Path("outputs/mpc/trials.jsonl"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    tasks = TASK_SETS.get(args.tasks) or [t.strip() for t in args.tasks.split(",") if t.strip()]
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise ValueError(f"unknown tasks {unknown}; expected {sorted(TASK_SETS)} or names from {list(TASKS)}")
    overrides = parse_set(args.set)
    cfg = PreTrainedConfig.from_pretrained(args.checkpoint)
    for key, value in overrides.items():
        if not hasattr(cfg, key):
            raise ValueError(f"--set {key}: the checkpoint's {cfg.type} config has no such field")
        setattr(cfg, key, tuple(value) if isinstance(getattr(cfg, key), tuple) else value)
    cfg.__post_init__()  # the config's own checks on the overridden values
    loaded = load_policy(args.checkpoint, device="cpu", policy_cfg=cfg)
    loaded.policy.generator = torch.Generator().manual_seed(0)
    start = time.perf_counter()
    result = evaluate(loaded, PlaygroundEnvConfig(task=tasks[0], cameras=[], split=args.split), tasks, args.cases,
                      seed=0, batch_size=args.cases)
    seconds = time.perf_counter() - start
    report = result["report"]
    row = {"name": args.name, "checkpoint": args.checkpoint, "split": args.split, "cases": args.cases,
           "overrides": overrides, "average": report["average"]["success"], "episodes": report["average"]["episodes"],
           "per_task": {t: v["success"] for t, v in report["per_task"].items()}, "eval_s": round(seconds, 1)}
    args.rows.parent.mkdir(parents=True, exist_ok=True)
    with open(args.rows, "a") as f:
        f.write(json.dumps(row) + "\n")
    print(json.dumps(row))


if __name__ == "__main__":
    main()
