"""Copy the headline numbers of a finished `lerobot-lfp reproduce` run into the README's `study` block, so every
figure there is the committed `summary.json`'s.

    .venv/bin/python benchmarks/study_readme.py results/state/summary.json [--hardware "2 CPU cores"]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from readme_tables import update_block  # noqa: E402

POLICIES = ("lmp", "gcbc", "bc", "mtbc")


def pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.1f}%"


def block(s: dict, summary_path: Path, hardware: str) -> str:
    pol, paper, chains = s["policies"], s["paper"], s.get("chains") or {}
    v = s["versions"]
    n_cases = s["preset_config"]["test_episodes_per_task"]
    lines = [f"`{s['command']}` at commit `{v['git_commit']}`: {s['wall_time_s'] / 60:.1f} min on {hardware} "
             f"(Python {v['python']}, LeRobot {v['lerobot']}); full report in "
             f"[{summary_path.parent}/README.md]({summary_path.parent}/README.md).", "",
             f"| policy | 18 tasks x {n_cases} test cases (95% CI) | paper | start moved 0.4 m | paper, 0.4 m "
             "| chains of 5 goals: average length |", "|---|---|---|---|---|---|"]
    for n in POLICIES:
        p = pol[n]
        chain = f"{chains[n]['average_length']:.2f}" if n in chains else "n/a"
        lines.append(f"| `{n}` | {pct(p['average'])} ({100 * p['ci95'][0]:.0f}-{100 * p['ci95'][1]:.0f}) | "
                     f"{pct(paper['state'].get(n))} | {pct(p['perturbation'].get('0.40'))} | "
                     f"{pct(paper['perturbed_0.4m'].get(n))} | {chain} |")
    abl = s["ablation"]
    lines += ["", f"Play budget (lmp, {abl['steps']:,} steps): " + ", ".join(
        f"{m} min {pct(a['average'])}" for m, a in abl["play_minutes"].items())
        + f"; bc on {abl['bc_demo_minutes']:g} min of demos {pct(abl['bc_average'])}."]
    missed = [t["target"] for t in s["targets"] if not t["met"]]
    lines.append("Targets missed: " + ("; ".join(missed) if missed else "none") + ".")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("summary", type=Path)
    parser.add_argument("--readme", type=Path, default=Path("README.md"))
    parser.add_argument("--hardware", default="2 CPU cores", help="the machine the run used, for the README")
    args = parser.parse_args()
    body = block(json.loads(args.summary.read_text()), args.summary, args.hardware)
    update_block(args.readme, "study", body)
    print(body)


if __name__ == "__main__":
    main()
