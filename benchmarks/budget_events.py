"""Does a small play budget fail the tasks play does seldom? Per task: play's event rate
(`results/playground/play_events.json`, oracle events per hour, from `benchmarks/playground_report.py`), the
validation successes of recipe trials on that budget (rows of a trials jsonl whose name starts with a prefix) and,
optionally, the test successes of a study's play-budget ablation; with Spearman's rank correlation of each against
the event rate.

    .venv/bin/python benchmarks/budget_events.py results/recipe/trials_session25.jsonl --prefix lmp30_default \
        --ablation outputs/reproduce/state25/eval/ablation.json --budget lmp_30min
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from scipy.stats import spearmanr

sys.path.insert(0, str(Path(__file__).resolve().parent))

from recipe_report import rows_of  # noqa: E402

EVENTS = Path(__file__).resolve().parents[1] / "results" / "playground" / "play_events.json"


def event_rates(path: Path = EVENTS) -> dict[str, float]:
    return json.loads(path.read_text())["events_per_hour"]


def trial_successes(jsonl: Path, prefix: str, tasks: list[str]) -> tuple[dict[str, int], int]:
    rows = [r for r in rows_of(jsonl) if r["name"].startswith(prefix)]
    if not rows:
        raise ValueError(f"no row of {jsonl} has a name starting with {prefix!r}")
    return ({t: sum(round(r["val_success"][t] * r["cases"]) for r in rows) for t in tasks},
            sum(r["cases"] for r in rows))


def ablation_successes(path: Path, budget: str, tasks: list[str]) -> tuple[dict[str, int], int]:
    runs = {r["name"]: r for r in json.loads(path.read_text())}
    if budget not in runs:
        raise ValueError(f"{path} has no budget {budget!r}; it has {sorted(runs)}")
    per_task = runs[budget]["test"][f"{0.0:.2f}"]["report"]["per_task"]
    return {t: per_task[t]["successes"] for t in tasks}, per_task[tasks[0]]["episodes"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("trials", type=Path)
    p.add_argument("--prefix", required=True, help="trial rows whose name starts with this")
    p.add_argument("--ablation", type=Path, help="a study's eval/ablation.json")
    p.add_argument("--budget", default="lmp_30min", help="its run name, e.g. lmp_30min")
    a = p.parse_args()
    rates = event_rates()
    tasks = list(rates)
    columns = {"validation": trial_successes(a.trials, a.prefix, tasks)}
    if a.ablation is not None:
        columns["test"] = ablation_successes(a.ablation, a.budget, tasks)
    print("| task | events per hour | " + " | ".join(f"{k} (of {n})" for k, (_, n) in columns.items()) + " |")
    print("|---|---|" + "---|" * len(columns))
    for t in sorted(tasks, key=rates.get):
        print(f"| {t} | {rates[t]:g} | " + " | ".join(str(c[t]) for c, _ in columns.values()) + " |")
    for k, (c, _) in columns.items():
        r = spearmanr([rates[t] for t in tasks], [c[t] for t in tasks])
        print(f"\nSpearman, events per hour against {k} successes: {r.statistic:.2f} (p = {r.pvalue:.3f})")


if __name__ == "__main__":
    main()
