"""The trial's table from `evaluate_arm.py`'s JSON files: one column per arm (a folder of its files, merged), rows
per goal kind and per task.

    python results/scene_goals/summarize.py results/scene_goals/current results/scene_goals/scene
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def pct(r: dict | None) -> str:
    if r is None:
        return "-"
    return f"{100 * r['success']:.1f}% ({r.get('successes', round(r['success'] * r['episodes']))}/{r['episodes']})"


def merged(folder: Path) -> dict:
    """An arm's results: every `evaluate_arm.py` file in `folder`, each goal kind's tasks pooled, its average the
    mean of the per-task rates (as `evaluation.stats` averages)."""
    out: dict = {}
    for path in sorted(folder.glob("*.json")):
        for kind, value in json.loads(path.read_text()).items():
            if kind not in ("withdrawn", "compound", "standard"):
                continue
            entry = out.setdefault(kind, {"report": {"per_task": {}}, "compound": None})
            entry["report"]["per_task"].update(value["report"]["per_task"])
            entry["compound"] = entry["compound"] or value.get("compound")
    for entry in out.values():
        rates = [r["success"] for r in entry["report"]["per_task"].values()]
        entry["report"]["average"] = {"success": sum(rates) / len(rates), "tasks": len(rates),
                                      "episodes": sum(r["episodes"] for r in entry["report"]["per_task"].values())}
    return out


def main(paths: list[str]) -> str:
    arms = {Path(p).name: merged(Path(p)) for p in paths}
    names = list(arms)
    lines = ["| goals | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]

    def avg(kind: str, arm: dict) -> str:
        if kind not in arm:
            return "-"
        a = arm[kind]["report"]["average"]
        k = sum(r["successes"] for r in arm[kind]["report"]["per_task"].values())
        return f"{100 * a['success']:.1f}% ({k}/{a['episodes']})"

    for kind, label in (("withdrawn", "withdrawn-hand goals, average over tasks"), ("standard", "standard cases, "
                                                                                  "average over tasks")):
        lines.append(f"| {label} | " + " | ".join(avg(kind, arms[n]) for n in names) + " |")
    for group in ("all", "without_lamp", "with_lamp"):
        cells = [pct(((arms[n].get("compound") or {}).get("compound") or {}).get(group)) for n in names]
        lines.append(f"| compound goals, {group.replace('_', ' ')} | " + " | ".join(cells) + " |")
    tasks = sorted({t for n in names for t in (arms[n].get("withdrawn") or {}).get("report", {}).get("per_task", {})})
    if tasks:
        lines += ["", "| withdrawn-hand goal, task | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        for t in tasks:
            lines.append(f"| {t} | " + " | ".join(pct(arms[n].get("withdrawn", {}).get("report", {})
                                                      .get("per_task", {}).get(t)) for n in names) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(main(sys.argv[1:]), end="")
