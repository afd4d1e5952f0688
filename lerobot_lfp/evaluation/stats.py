"""Success rates with 95% confidence intervals (Wilson score: sound at 0% and 100%, unlike the normal one)."""

from __future__ import annotations

import math

Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion, as fractions in [0, 1]."""
    if n <= 0:
        raise ValueError(f"need at least one episode for a confidence interval, got n={n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in 0..{n}, got {successes}")
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def task_report(successes: dict[str, list[bool]]) -> dict:
    """Per-task success and the average over tasks, each with a 95% interval.

    The average is the mean of the per-task rates (the paper's "average over 18 tasks"); its interval is
    Wilson's on the pooled episodes, exact for equal episodes per task and a fair summary otherwise.
    """
    if not successes:
        raise ValueError("no task results to report")
    per_task = {}
    for task, outcomes in successes.items():
        k, n = sum(bool(o) for o in outcomes), len(outcomes)
        lo, hi = wilson_interval(k, n)
        per_task[task] = {"success": k / n, "successes": k, "episodes": n, "ci95": [lo, hi]}
    k_all = sum(r["successes"] for r in per_task.values())
    n_all = sum(r["episodes"] for r in per_task.values())
    lo, hi = wilson_interval(k_all, n_all)
    average = sum(r["success"] for r in per_task.values()) / len(per_task)
    return {"per_task": per_task, "average": {"success": average, "episodes": n_all, "tasks": len(per_task),
                                              "ci95": [lo, hi]}}


def report_markdown(report: dict, title: str) -> str:
    """The report as a markdown table (percentages)."""
    lines = [f"### {title}", "", "| task | success | 95% CI | episodes |", "|---|---|---|---|"]
    for task, r in report["per_task"].items():
        lines.append(f"| {task} | {100 * r['success']:.1f}% | {100 * r['ci95'][0]:.0f}-{100 * r['ci95'][1]:.0f}% "
                     f"| {r['episodes']} |")
    a = report["average"]
    lines.append(f"| **average ({a['tasks']} tasks)** | **{100 * a['success']:.1f}%** | "
                 f"{100 * a['ci95'][0]:.0f}-{100 * a['ci95'][1]:.0f}% | {a['episodes']} |")
    return "\n".join(lines) + "\n"
