"""Success against training time, read from a lerobot-train / lerobot-lfp train log with in-training eval
on `--env.task=all` (episode i of an evaluation runs test case seed start_seed + i: task TASKS[seed % 18]).

    .venv/bin/python benchmarks/learning_curve.py outputs/lmp_state_run.log --name lmp_state [--seed 1000]

Writes `results/training/<name>_curve.json` / `.md` and the README's `curve` table.
"""

from __future__ import annotations

import argparse
import ast
import json
import re
import sys
from datetime import datetime
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from readme_tables import update_block  # noqa: E402

from lerobot_lfp.envs.tasks import TASKS  # noqa: E402

STAMP = re.compile(r"INFO (\d{4}-\d\d-\d\d \d\d:\d\d:\d\d)")
EVAL_AT = re.compile(r"Eval policy at step (\d+)")
PER_TASK = re.compile(r"Suite per_task aggregated: (\[.*\])")


def parse(log: str, start_seed: int) -> list[dict]:
    lines = log.replace("\r", "\n").splitlines()
    stamps = [STAMP.search(line) for line in lines]
    start = next(datetime.fromisoformat(m.group(1)) for m in stamps if m)
    points, step = [], None
    for line, stamp in zip(lines, stamps, strict=True):
        if m := EVAL_AT.search(line):
            step = int(m.group(1))
        elif (m := PER_TASK.search(line)) and step is not None:
            groups = ast.literal_eval(m.group(1))
            successes = [s for g in groups for s in g["metrics"]["successes"]]
            per_task: dict[str, list[bool]] = {}
            for i, ok in enumerate(successes):
                per_task.setdefault(TASKS[(start_seed + i) % len(TASKS)], []).append(bool(ok))
            minutes = (datetime.fromisoformat(stamp.group(1)) - start).total_seconds() / 60 if stamp else None
            points.append({"step": step, "minutes": round(minutes, 1) if minutes is not None else None,
                           "success": sum(successes) / len(successes), "episodes": len(successes),
                           "per_task": {t: sum(v) / len(v) for t, v in per_task.items()}})
            step = None
    return points


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("log", type=Path)
    parser.add_argument("--name", required=True)
    parser.add_argument("--seed", type=int, default=1000, help="the run's --seed (first eval episode's seed)")
    parser.add_argument("--out", type=Path, default=Path("results/training"))
    parser.add_argument("--readme", type=Path, default=Path("README.md"))
    args = parser.parse_args()
    points = parse(args.log.read_text(errors="replace"), args.seed)
    if not points:
        raise SystemExit(f"no in-training evaluation found in {args.log}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{args.name}_curve.json").write_text(json.dumps(points, indent=2) + "\n")
    best = max(points, key=lambda p: p["success"])
    lines = ["| optimizer step | minutes of training (incl. evals) | success, 36 test cases |", "|---|---|---|"]
    lines += [f"| {p['step']} | {p['minutes']} | {100 * p['success']:.1f}% |" for p in points]
    lines.append(f"\nBest: {100 * best['success']:.1f}% at step {best['step']} ({best['minutes']} min). "
                 f"Per task at the best step: " + ", ".join(f"{t} {100 * v:.0f}%"
                                                             for t, v in sorted(best["per_task"].items())))
    table = "\n".join(lines)
    (args.out / f"{args.name}_curve.md").write_text(table + "\n")
    update_block(args.readme, "curve", table)
    print(table)


if __name__ == "__main__":
    main()
