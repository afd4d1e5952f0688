"""`lerobot-lfp reproduce`: argument parsing for the study (see `lerobot_lfp.study.pipeline`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parser(sub) -> None:
    r = sub.add_parser("reproduce", help="the paper's study end to end: collect, train, evaluate, report")
    r.add_argument("--preset", required=True,
                   help="smoke (minutes, CI), state (2 CPU cores, hours) or pixels-gpu (one GPU)")
    r.add_argument("--out", type=Path, default=None, help="where the results go (default: results/<preset>)")
    r.add_argument("--work", type=Path, default=None,
                   help="datasets, checkpoints, logs (default: outputs/reproduce/<preset>); rerun to continue")
    r.add_argument("--report-only", action="store_true",
                   help="run nothing: rewrite the report (and its analysis) from the jobs already done, e.g. after "
                        "editing NOTES.md; jobs not done are left out where the report allows it (chains)")
    r.add_argument("--only", nargs="+", default=None, metavar="JOB",
                   help="run just these jobs (e.g. train_lmp eval_lmp) and those they need, then stop without a "
                        "report; job names as in <work>/logs")


def _exit_on_sigterm(signum, frame) -> None:
    """SIGTERM (`kill`, a scheduler) ends the study as Ctrl-C does: its running jobs are stopped and its wall time
    so far is recorded, instead of the process vanishing and leaving its training subprocesses behind."""
    raise SystemExit(128 + signum)


def run(args: argparse.Namespace) -> int:
    import signal

    from lerobot_lfp.study.pipeline import Study
    from lerobot_lfp.study.presets import get_preset

    signal.signal(signal.SIGTERM, _exit_on_sigterm)

    preset = get_preset(args.preset)
    out = args.out or Path("results") / preset.name
    work = args.work or Path("outputs/reproduce") / preset.name
    if args.only and args.report_only:
        raise SystemExit("--only runs jobs and writes no report; --report-only runs none: give one of them")
    command = "lerobot-lfp " + " ".join(a for a in sys.argv[1:] if a != "--report-only")
    summary = Study(preset, work, out).run(command, report_only=args.report_only, only=args.only)
    if summary is None:
        print(f"ran {args.only} and what they need under {work}; no report (run without --only for it)")
        return 0
    print(f"wrote {out / 'README.md'} and {out / 'summary.json'} "
          f"({summary['wall_time_s'] / 60:.1f} min of wall time)")
    return 0
