"""Compound goals' results by kind of case: with a light among the two changes or without, and by pair of parts.

A light's change reads unlike a part's (a 0/1 toggle, which the play recipe's default hides from the goal), so the
share of compound goals reached is reported for the two halves apart (`envs.scene_goals`: odd cases change a light,
even ones none) and per pair of desk parts.
"""

from __future__ import annotations

from lerobot_lfp.evaluation.stats import wilson_interval


def _rate(outcomes: list[bool]) -> dict:
    k, n = sum(outcomes), len(outcomes)
    return {"success": k / n, "successes": k, "episodes": n, "ci95": list(wilson_interval(k, n))}


def compound_report(seeds: list[int], successes: list[bool], split: str) -> dict:
    """Success over compound cases `seeds` (one outcome each): all, with a lamp, without, and per pair of parts."""
    from lerobot_lfp.envs.scene_goals import compound_case

    if len(seeds) != len(successes) or not seeds:
        raise ValueError(f"need one outcome per compound case, got {len(successes)} for {len(seeds)} seeds")
    groups: dict[str, list[bool]] = {"with_lamp": [], "without_lamp": []}
    pairs: dict[str, list[bool]] = {}
    for seed, ok in zip(seeds, successes, strict=True):
        case = compound_case(int(seed), split)
        groups["with_lamp" if case.with_lamp else "without_lamp"].append(bool(ok))
        pairs.setdefault("+".join(sorted(case.parts)), []).append(bool(ok))
    return {"all": _rate([bool(s) for s in successes]),
            **{g: _rate(v) for g, v in groups.items() if v},
            "pairs": {p: _rate(v) for p, v in sorted(pairs.items())}}


def compound_markdown(report: dict, title: str) -> str:
    """The compound report as a markdown table (percentages)."""
    lines = [f"### {title}", "", "| compound goals | success | 95% CI | episodes |", "|---|---|---|---|"]
    rows = [(k.replace("_", " "), report[k]) for k in ("all", "without_lamp", "with_lamp") if k in report]
    rows += [(f"{p}", r) for p, r in report["pairs"].items()]
    for name, r in rows:
        lines.append(f"| {name} | {100 * r['success']:.1f}% | {100 * r['ci95'][0]:.0f}-{100 * r['ci95'][1]:.0f}% "
                     f"| {r['episodes']} |")
    return "\n".join(lines) + "\n"
