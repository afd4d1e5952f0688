"""Two chain evaluations of the same seeded chains, compared chain by chain.

The average length mixes the first subtask (which a run-time change after a goal change cannot touch) with the later
ones, and one chain's draw moves it by up to 5: this prints, per pair, the average lengths, how many chains got longer
or shorter, the first subtasks done, and the later subtasks (2-5) done of those reached, which is where a change in
how a policy takes a new goal shows. Each side is a `lerobot-lfp eval --chains=N` output dir (its eval_info.json)
or a json with the same `chains.lengths` (the study's `eval/chains_<policy>.json`, the files kept in results/),
e.g. lmp's validation chains with its plans drawn (the default) against the proposal's mean, at three checkpoints:

    .venv/bin/python benchmarks/chains_paired.py \
        results/recipe/study_scale/lmp_plans_drawn/ckSTEP_chains_temp05.json \
        results/recipe/study_scale/lmp_plan_mean/ckSTEP_chains_mean.json --steps 020000 025000 030000
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def chains_report(path: Path) -> dict:
    """The `chains` report of an evaluation: a `lerobot-lfp eval --chains=N` output dir (its eval_info.json) or a
    json file with the same `chains` (the study's `eval/chains_<policy>.json`)."""
    info = path / "eval_info.json" if path.is_dir() else path
    if not info.exists():
        raise FileNotFoundError(f"{info} does not exist: expected a `lerobot-lfp eval --chains=N` output dir or its "
                                "json")
    return json.loads(info.read_text())["chains"]


def lengths(path: Path) -> list[int]:
    """The chain lengths of an evaluation (every run, stream after stream, where it ran several)."""
    return [int(x) for x in chains_report(path)["lengths"]]


def later_subtasks(chain_lengths: list[int]) -> tuple[int, int]:
    """(done, reached) over subtasks 2-5: subtask k is reached when k-1 are done."""
    reached = sum(sum(n >= k - 1 for n in chain_lengths) for k in range(2, 6))
    done = sum(sum(n >= k for n in chain_lengths) for k in range(2, 6))
    return done, reached


def compare(a: list[int], b: list[int]) -> dict:
    if len(a) != len(b):
        raise ValueError(f"the two evaluations ran {len(a)} and {len(b)} chains; expected the same seeded chains")
    done_a, reached_a = later_subtasks(a)
    done_b, reached_b = later_subtasks(b)
    pairs = list(zip(a, b, strict=True))
    return {"chains": len(a), "average": [sum(a) / len(a), sum(b) / len(b)],
            "longer": sum(y > x for x, y in pairs), "shorter": sum(y < x for x, y in pairs),
            "first_done": [sum(n >= 1 for n in a), sum(n >= 1 for n in b)],
            "later_done": [done_a, done_b], "later_reached": [reached_a, reached_b]}


def row(label: str, a: list[int], b: list[int]) -> str:
    r = compare(a, b)
    (da, db), (ra, rb) = r["later_done"], r["later_reached"]
    return (f"| {label} | {r['average'][0]:.2f} / {r['average'][1]:.2f} | {r['longer']} / {r['shorter']} | "
            f"{r['first_done'][0]} / {r['first_done'][1]} | {da}/{ra} ({100 * da / ra:.1f}%) / "
            f"{db}/{rb} ({100 * db / rb:.1f}%) |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", help="the baseline's output dir or json (may contain the literal STEP, see --steps)")
    ap.add_argument("b", help="the change's, on the same seeded chains")
    ap.add_argument("--steps", nargs="*", default=[""], help="values substituted for STEP in both paths")
    args = ap.parse_args()
    print("| checkpoint | average length (a / b) | b longer / shorter | first subtask done (a / b) | "
          "subtasks 2-5 done of reached (a / b) |")
    print("|---|---|---|---|---|")
    all_a: list[int] = []
    all_b: list[int] = []
    for step in args.steps:
        a, b = (lengths(Path(p.replace("STEP", step))) for p in (args.a, args.b))
        print(row(step or "-", a, b))
        all_a += a
        all_b += b
    print(row(f"all ({len(all_a)} chains)", all_a, all_b))  # every column is a sum over chains


if __name__ == "__main__":
    main()
