"""Render the recipe trials (`outputs/recipe/trials.jsonl`, written by `recipe_trials.py`) into
`results/recipe/README.md`'s `trials` table, and add its raw rows to `results/recipe/trials.jsonl` (the committed
rows are kept).
The plain goal-conditioned MLP's rows (`outputs/recipe/gc_mlp.jsonl`, `gc_mlp_reference.py`) go to the
`gc_mlp` table and `results/recipe/gc_mlp.jsonl` the same way.

    .venv/bin/python benchmarks/recipe_report.py
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from readme_tables import update_block  # noqa: E402

GRASPS = ("grasp_lift", "grasp_upright", "grasp_flat")


def lines_of(path: Path) -> list[str]:
    return [line for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def merge_into(kept: Path, new: Path) -> None:
    """Append `new`'s rows that `kept` lacks: a fresh checkout's outputs/ holds only this session's trials, and
    the committed rows must not be lost."""
    old = lines_of(kept)
    seen = set(old)
    kept.write_text("".join(f"{line}\n" for line in old + [x for x in lines_of(new) if x not in seen]))


def rows_of(path: Path) -> list[dict]:
    rows = [json.loads(line) for line in lines_of(path)]
    latest = {}
    for r in rows:  # a rerun of a trial replaces its earlier row
        if r.get("name") and r["steps"] >= 100:
            latest[r["name"]] = r
    return list(latest.values())


def table(rows: list[dict]) -> str:
    lines = ["| trial | policy | data | steps | overrides | validation success | grasp_* (each) | "
             "train loss | gripper acc. (train) | run-time variants / curve |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        v = r["val_success"]
        n = r["cases"] * (len(v) - 1)
        grasps = " / ".join(f"{100 * v[t]:.0f}" for t in GRASPS if t in v) or "-"
        sets = " ".join(f"{k}={val}" for k, val in r["set"].items()) or "(defaults)"
        last = r["last"]
        extra = "; ".join(f"{k}: {100 * s['average']:.1f}%" for k, s in r.get("variants", {}).items())
        curve = r.get("curve") or {}
        if len(curve) > 1:
            extra = "; ".join(f"{k}: {100 * s:.1f}%" for k, s in sorted(curve.items(), key=lambda kv: int(kv[0])))
        acc = last.get("gripper_accuracy")
        lines.append(f"| {r['name']} | {r['policy']} | {r['data']} | {r['steps']:,} | `{sets}` | "
                     f"**{100 * v['average']:.1f}%** of {n} | {grasps} | {last['action_nll']:.3g} | "
                     f"{'-' if acc is None else f'{acc:.3f}'} | {extra or '-'} |")
    return "\n".join(lines)


GC_MLP_FIELDS = ("seed", "minutes", "goal_low", "goal_high", "steps", "batch", "hidden", "layers", "head", "chunk",
                 "exec", "keep", "abs", "no_diff", "fixed_scale", "until_event", "event_mix", "velocity", "reach_scale",
                 "pose_weight")
GC_MLP_DEFAULTS = {"seed": 0, "head": "mse", "chunk": 1, "exec": 1, "keep": "all", "abs": False, "no_diff": False,
                   "fixed_scale": False, "until_event": 0, "event_mix": 1.0, "velocity": 0, "reach_scale": False,
                   "pose_weight": 1.0}


def gc_mlp_table(rows: list[dict]) -> str:
    lines = ["| run | play | goal offset | steps x batch | changes from the first row | validation success | "
             "grasp_* (each) | buttons (each) | curve |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        v = r["val_success"]
        n = r["cases"] * (len(v) - 1)
        changes = " ".join(f"{k}={r.get(k)}" for k in GC_MLP_FIELDS
                           if k in GC_MLP_DEFAULTS and r.get(k, GC_MLP_DEFAULTS[k]) != GC_MLP_DEFAULTS[k])
        grasps = " / ".join(f"{100 * v[t]:.0f}" for t in GRASPS)
        buttons = " / ".join(f"{100 * v[f'push_{c}_button']:.0f}" for c in ("red", "green", "blue"))
        curve = "; ".join(f"{k}: {100 * s:.1f}%" for k, s in sorted(r["curve"].items(), key=lambda kv: int(kv[0])))
        lines.append(f"| {r['name']} | {r['minutes']} min | {r['goal_low']}-{r['goal_high']} | "
                     f"{r['steps']:,} x {r['batch']} | `{changes or '-'}` | **{100 * v['average']:.1f}%** of {n} | "
                     f"{grasps} | {buttons} | {curve if len(r['curve']) > 1 else '-'} |")
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trials", type=Path, default=Path("outputs/recipe/trials.jsonl"))
    p.add_argument("--out", type=Path, default=Path("results/recipe"))
    a = p.parse_args()
    merge_into(a.out / "trials.jsonl", a.trials)
    rows = rows_of(a.out / "trials.jsonl")
    update_block(a.out / "README.md", "trials", table(rows))
    print(table(rows))
    gc_mlp = a.trials.parent / "gc_mlp.jsonl"
    merge_into(a.out / "gc_mlp.jsonl", gc_mlp)
    gc_rows = rows_of(a.out / "gc_mlp.jsonl")
    update_block(a.out / "README.md", "gc_mlp", gc_mlp_table(gc_rows))
    print(gc_mlp_table(gc_rows))


if __name__ == "__main__":
    main()
