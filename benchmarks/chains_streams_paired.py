"""Two chain evaluations on random streams of the same 100 seeded chains, compared by each chain's mean length.

`lerobot-lfp eval --chains=N --chain_streams=K` keeps every run's length, stream after stream. This takes the first
K streams of each side, each chain's mean over them, and prints both averages (and each stream's) and the paired
difference b - a with a 95% t-interval over the chains, e.g. lmp trained 45,000 steps against the study's 30,000:

    .venv/bin/python benchmarks/chains_streams_paired.py \
        results/recipe/study_scale/lmp_45k/ck030000_chains_streams5.json \
        results/recipe/study_scale/lmp_45k/ck045000_chains_run45k.json --streams 3
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from chains_paired import chains_report
from scipy import stats


def stream_lengths(path: Path, streams: int) -> np.ndarray:
    """(streams, chains) lengths of the first `streams` streams of an evaluation (`chains_paired.chains_report`)."""
    report = chains_report(path)
    have = report.get("rng_streams", 1)
    if streams > have:
        raise ValueError(f"{path} ran {have} streams; asked for {streams}")
    return np.asarray(report["lengths"], dtype=np.float64).reshape(have, -1)[:streams]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--streams", type=int, default=1)
    args = ap.parse_args()
    a, b = stream_lengths(args.a, args.streams), stream_lengths(args.b, args.streams)
    if a.shape != b.shape:
        raise ValueError(f"the two evaluations ran {a.shape[1]} and {b.shape[1]} chains; expected the same chains")
    d = b.mean(0) - a.mean(0)
    lo, hi = stats.t.interval(0.95, len(d) - 1, loc=d.mean(), scale=stats.sem(d))

    def streams_of(x: np.ndarray) -> str:
        return " / ".join(f"{v:.2f}" for v in x.mean(1))

    print(f"a {a.mean():.2f} (streams {streams_of(a)}), b {b.mean():.2f} (streams {streams_of(b)}); "
          f"b - a {d.mean():+.2f} (95% CI {lo:+.2f} to {hi:+.2f}, paired over {len(d)} chains)")


if __name__ == "__main__":
    main()
