"""Write `results/recipe/README.md` from the trial rows in `results/recipe/trials/*.jsonl`: one table per file.

Each file holds the rows of one comparison (its name says what it compares); `docs/policies.md` reads them into the
table of defaults and the trials they won. New rows from `recipe_trials.py` (`outputs/recipe/trials.jsonl`) or
`gc_mlp_reference.py` (`outputs/recipe/gc_mlp.jsonl`) are added to a file with `--into NAME`; rows already kept are
never dropped, and a rerun of a trial (same name) replaces its earlier row in the table.

    .venv/bin/python benchmarks/recipe_report.py                                   # only rewrite the README
    .venv/bin/python benchmarks/recipe_report.py --new outputs/recipe/trials.jsonl --into recipe_grid
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

GRASPS = ("grasp_lift", "grasp_upright", "grasp_flat")
GC_MLP = "gc_mlp_reference"
EVAL = (
    "lerobot-lfp eval --policy.path=<checkpoint> --env.type=playground --env.cameras=[] --env.split=val "
    "--eval.n_episodes=8 --output_dir=DIR"
)
CHAINS = (
    "lerobot-lfp eval --policy.path=<checkpoint> --env.type=playground --env.cameras=[] --env.split=val "
    "--chains=100 --output_dir=DIR"
)
# study_scale/: what each entry compares and the command that makes it; checkpoints are the state study's
# (`<work>/train/<policy>/checkpoints/<step>/pretrained_model`) unless the entry trains its own.
STUDY_SCALE = {
    "lmp_45k": (
        "lmp trained 45,000 steps with the state preset's settings, against the study's 30,000-step pick "
        "(`ck030000_chains_streams5.json`)",
        f"`{EVAL}`; `{CHAINS} --chain_streams=3`",
    ),
    "lmp_plan_mean": (
        "the study's lmp with its plans taken as the proposal's mean",
        f"`{EVAL} --policy.plan_sampling=mean`; `{CHAINS} --policy.plan_sampling=mean`",
    ),
    "lmp_plans_drawn": (
        "the same checkpoints with their plans drawn (the default; these runs also set a sampling "
        "temperature, which acts on nothing with the MSE head and is now refused)",
        f"`{EVAL}`; `{CHAINS}`",
    ),
    "lmp_n_action_steps": (
        "the study's lmp executing 16 (the default), 8 or 4 actions of each chunk",
        f"`{EVAL} --policy.n_action_steps=K`; `{CHAINS} --policy.n_action_steps=K`",
    ),
    "lmp_constant_lr": (
        "the whole state study with lmp at a constant learning rate (test cases)",
        "`lerobot-lfp reproduce --preset state` with lmp's `lr_schedule=constant`",
    ),
    "lmp_seed1001": (
        "the study's lmp retrained with training seed 1001 (test cases)",
        "`benchmarks/study_training_seed.py --from <work> --work <new work> --policy lmp --seed 1001 --no-perturbed`",
    ),
    "gcbc_gmm_head_30k": (
        "the study's gcbc jobs with `action_head=gmm` (test cases)",
        "`lerobot-lfp reproduce --preset state --only eval_gcbc chains_gcbc` with gcbc's `action_head=gmm`",
    ),
}


def lines_of(path: Path) -> list[str]:
    return [line for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def merge_into(kept: Path, new: Path) -> int:
    """Append `new`'s rows that `kept` lacks (a fresh checkout's outputs/ holds only the trials run there, and the
    committed rows must not be lost); returns how many were added."""
    old = lines_of(kept)
    seen = set(old)
    added = [x for x in lines_of(new) if x not in seen]
    kept.parent.mkdir(parents=True, exist_ok=True)
    kept.write_text("".join(f"{line}\n" for line in old + added))
    return len(added)


def rows_of(path: Path) -> list[dict]:
    latest = {}
    for r in (json.loads(line) for line in lines_of(path)):  # a rerun of a trial replaces its earlier row
        if r.get("name") and r["steps"] >= 100:
            latest[r["name"]] = r
    return list(latest.values())


def curve_of(r: dict) -> str:
    curve = r.get("curve") or {}
    if len(curve) < 2:
        return "-"
    return "; ".join(f"{k}: {100 * s:.1f}%" for k, s in sorted(curve.items(), key=lambda kv: int(kv[0])))


def table(rows: list[dict]) -> str:
    lines = [
        "| trial | policy | data | steps | seed | overrides | validation success | grasp_* (each) | "
        "train loss | run-time variants / curve |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        v = r["val_success"]
        n = r["cases"] * (len(v) - 1)
        grasps = " / ".join(f"{100 * v[t]:.0f}" for t in GRASPS if t in v) or "-"
        sets = " ".join(f"{k}={val}" for k, val in r["set"].items()) or "(defaults)"
        extra = "; ".join(f"{k}: {100 * s['average']:.1f}%" for k, s in r.get("variants", {}).items())
        extra = curve_of(r) if curve_of(r) != "-" else (extra or "-")
        lines.append(
            f"| {r['name']} | {r['policy']} | {r['data']} | {r['steps']:,} | {r.get('seed', 0)} | "
            f"`{sets}` | **{100 * v['average']:.1f}%** of {n} | {grasps} | "
            f"{r['last']['action_nll']:.3g} | {extra} |"
        )
    return "\n".join(lines)


GC_MLP_DEFAULTS = {
    "seed": 0,
    "head": "mse",
    "chunk": 1,
    "exec": 1,
    "keep": "all",
    "abs": False,
    "no_diff": False,
    "fixed_scale": False,
    "until_event": 0,
    "event_mix": 1.0,
    "velocity": 0,
    "reach_scale": False,
    "pose_weight": 1.0,
}


def gc_mlp_table(rows: list[dict]) -> str:
    lines = [
        "| run | play | goal offset | steps x batch | changes from the script's defaults | validation success | "
        "grasp_* (each) | buttons (each) | curve |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        v = r["val_success"]
        n = r["cases"] * (len(v) - 1)
        changes = " ".join(f"{k}={r.get(k)}" for k, d in GC_MLP_DEFAULTS.items() if r.get(k, d) != d)
        grasps = " / ".join(f"{100 * v[t]:.0f}" for t in GRASPS)
        buttons = " / ".join(f"{100 * v[f'push_{c}_button']:.0f}" for c in ("red", "green", "blue"))
        lines.append(
            f"| {r['name']} | {r['minutes']} min | {r['goal_low']}-{r['goal_high']} | "
            f"{r['steps']:,} x {r['batch']} | `{changes or '-'}` | **{100 * v['average']:.1f}%** of {n} | "
            f"{grasps} | {buttons} | {curve_of(r)} |"
        )
    return "\n".join(lines)


def commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def readme(trials: Path) -> str:
    parts = [
        "# Recipe trials: validation success of each setting against its alternative",
        "",
        f"Written by `.venv/bin/python benchmarks/recipe_report.py` at commit `{commit()}` from the rows in "
        "`trials/*.jsonl`; [docs/policies.md](../../docs/policies.md) reads them into the table of defaults "
        "and what each won against. Every success is on validation cases (`--env.split=val`), never on the "
        "test cases. A row is one `benchmarks/recipe_trials.py` run (one for `gc_mlp_reference.py`); its "
        "`set` overrides the policy type's defaults as they were at the commit that ran it, so a row "
        "compares with the other rows of its own file. `bash benchmarks/recipe_all.sh` reruns the grid of "
        "`recipe_grid.jsonl` and the reference MLPs; `study_scale/` holds evaluations of the study's own "
        "checkpoints and runs (named for what they compare).",
        "",
    ]
    for path in sorted(trials.glob("*.jsonl")):
        rows = rows_of(path)
        parts += [f"## `{path.name}`", "", gc_mlp_table(rows) if path.stem == GC_MLP else table(rows), ""]
    scale = trials.parent / "study_scale"
    entries = sorted(p.name.split(".")[0].removesuffix("_eval").removesuffix("_chains") for p in scale.iterdir())
    parts += ["## `study_scale/`", "", "| entry | compares | made by |", "|---|---|---|"]
    for name in dict.fromkeys(entries):
        what, command = STUDY_SCALE.get(name, ("(not described in recipe_report.STUDY_SCALE)", "-"))
        parts.append(f"| `{name}` | {what} | {command} |")
    return "\n".join(parts) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("results/recipe"))
    p.add_argument("--new", type=Path, default=None, help="a jsonl of new trial rows to keep")
    p.add_argument("--into", default=None, help="the trials file (name without .jsonl) the new rows go to")
    a = p.parse_args()
    if (a.new is None) != (a.into is None):
        p.error("--new and --into go together")
    if a.new is not None:
        if not a.new.is_file():
            p.error(f"--new {a.new}: no such file")
        print(f"{merge_into(a.out / 'trials' / f'{a.into}.jsonl', a.new)} rows added to trials/{a.into}.jsonl")
    (a.out / "README.md").write_text(readme(a.out / "trials"))
    print(f"wrote {a.out / 'README.md'}")


if __name__ == "__main__":
    main()
