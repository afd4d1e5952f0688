"""results/mpc/README.md's trials table from the rows `benchmarks/mpc_trial.py` appends (results/mpc/trials.jsonl).

    .venv/bin/python benchmarks/mpc_report.py [--rows results/mpc/trials.jsonl]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

START, END = "<!-- trials:start -->", "<!-- trials:end -->"


def table(rows: list[dict]) -> str:
    tasks = list(rows[0]["per_task"]) if rows else []
    short = [t.replace("push_", "").replace("_button", "").replace("_sliding", " door").replace("_drawer", " drawer")
             for t in tasks]
    lines = ["| trial | checkpoint step | overrides | success | " + " | ".join(short) + " |",
             "|---|---|---|---|" + "---|" * len(tasks)]
    for r in rows:
        step = Path(r["checkpoint"]).parent.name.lstrip("0") or "0"
        over = " ".join(f"`{k}={json.dumps(v)}`" for k, v in r["overrides"].items()) or "(defaults)"
        cells = " | ".join(f"{round(100 * r['per_task'][t])}" for t in tasks)
        lines.append(f"| {r['name']} | {step} | {over} | **{100 * r['average']:.1f}%** of {r['episodes']} | {cells} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=Path, default=Path("results/mpc/trials.jsonl"))
    ap.add_argument("--readme", type=Path, default=Path("results/mpc/README.md"))
    args = ap.parse_args()
    rows = [json.loads(line) for line in args.rows.read_text().splitlines() if line.strip()]
    text = args.readme.read_text()
    if START not in text or END not in text:
        raise ValueError(f"{args.readme} has no {START} ... {END} block to fill")
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    args.readme.write_text(f"{head}{START}\n{table(rows)}\n{END}{tail}")


if __name__ == "__main__":
    main()
