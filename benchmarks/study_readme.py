"""Copy the headline numbers of a finished `lerobot-lfp reproduce` run into the README's `study` block.

    .venv/bin/python benchmarks/study_readme.py results/state/summary.json [--run-note "..."]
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


def block(s: dict, summary_path: Path, run_note: str | None = None) -> str:
    """`run_note` replaces "N min on this 2-core machine" when the run was made of parts (its NOTES say which)."""
    pol, paper = s["policies"], s["paper"]
    run = run_note or f"{s['wall_time_s'] / 60:.0f} min on this 2-core machine"
    lines = [f"Preset `{s['preset']}`, `{s['command']}`: {run}; "
             f"full report in [{summary_path.parent}/README.md]({summary_path.parent}/README.md).", "",
             "| | " + " | ".join(POLICIES) + " |", "|---|" + "---|" * len(POLICIES),
             "| 18-task average (95% CI) | " + " | ".join(
                 f"{pct(pol[n]['average'])} ({100 * pol[n]['ci95'][0]:.0f}-{100 * pol[n]['ci95'][1]:.0f})"
                 for n in POLICIES) + " |",
             "| paper | " + " | ".join(pct(paper["state"].get(n)) for n in POLICIES) + " |",
             "| start perturbed 0.4 m | " + " | ".join(pct(pol[n]["perturbation"].get("0.40")) for n in POLICIES)
             + " |",
             "| paper, 0.4 m | " + " | ".join(pct(paper["perturbed_0.4m"].get(n)) for n in POLICIES) + " |", ""]
    cov = s["coverage"]
    ratio = (cov.get("play_vs") or {})
    resets = (f" ({ratio['demos_with_resets']:.2f}x with each demo charged a scene reset; paper 4.2x)"
              if "demos_with_resets" in ratio else " (paper 4.2x)")
    chains = s.get("chains") or {}
    chain_line = (f" Chains of five goals ({', '.join(sorted({str(c['chains']) for c in chains.values()}))} test "
                  "chains), average length: "
                  + ", ".join(f"{n} {c['average_length']:.2f}"
                              + (f" (over {c['rng_streams']} random streams)" if "rng_streams" in c else "")
                              for n, c in chains.items())
                  + "." if chains else "")
    lines.append(f"Coverage at {cov['at_minutes']:g} min of collection: play / demos "
                 f"{ratio.get('demos', 0):.2f}x{resets}, play / random {ratio.get('random', 0):.2f}x "
                 "(paper 14.4x). Play budget (LMP, "
                 f"{s['ablation']['steps']} steps, picked on validation): " + ", ".join(
                     f"{m} min {pct(v['average'])}" for m, v in s["ablation"]["play_minutes"].items())
                 + f"; BC on {s['ablation']['bc_demo_minutes']:g} min of demos {pct(s['ablation']['bc_average'])}."
                 + chain_line)
    missed = [t["target"] for t in s["targets"] if not t["met"]]
    lines.append("")
    lines.append("Targets missed: " + ("; ".join(missed) if missed else "none") + ".")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("summary", type=Path)
    parser.add_argument("--readme", type=Path, default=Path("README.md"))
    parser.add_argument("--run-note", default=None,
                        help='what the run was, for one made of parts (default: "N min on this 2-core machine")')
    args = parser.parse_args()
    body = block(json.loads(args.summary.read_text()), args.summary, args.run_note)
    update_block(args.readme, "study", body)
    print(body)


if __name__ == "__main__":
    main()
