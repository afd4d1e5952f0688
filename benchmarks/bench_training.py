"""Training throughput on this machine: stock `lerobot-train` (LeRobotDataset windows) against
`lerobot-lfp train` (in-memory windows), same policy config, same data, same number of steps.

    .venv/bin/python benchmarks/bench_training.py --root outputs/play60 [--steps 150] [--policies lmp,gcbc]

Reads lerobot-train's own log lines (`updt_s`, `data_s`: the mean update and data-loading time per step) and
writes `results/training/throughput.json` and docs/benchmarks.md's throughput table.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from readme_tables import update_block  # noqa: E402

LOG = re.compile(r"step:(\d+) .*updt_s:([\d.]+) data_s:([\d.]+)")


def run(entry: list[str], config: str, root: Path, repo: str, steps: int, batch: int, *extra: str) -> dict:
    out = Path(tempfile.mkdtemp()) / "run"
    bin_dir = Path(sys.executable).parent
    cmd = [*entry, f"--config_path=configs/{config}.json", f"--dataset.root={root}",
           f"--dataset.repo_id={repo}", f"--steps={steps}", f"--batch_size={batch}", "--eval_freq=0",
           "--save_checkpoint=false", f"--log_freq={max(1, steps // 3)}", "--num_workers=0",
           f"--output_dir={out}", *extra]
    cmd[0] = str(bin_dir / cmd[0])
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "HF_HUB_OFFLINE": "1"})
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-3000:])
    rows = [(int(s), float(u), float(d)) for s, u, d in LOG.findall(proc.stderr + proc.stdout)]
    _, updt, data = rows[-1]  # the last logging interval: past start-up
    step_s = updt + data
    return {"updt_s": updt, "data_s": data, "steps_per_s": round(1 / step_s, 2),
            "windows_per_s": round(batch / step_s, 1), "data_fraction": round(data / step_s, 3),
            "wall_s_including_startup": round(wall, 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", type=Path, required=True)
    parser.add_argument("--repo-id", default="local/lfp_play")
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--policies", default="lmp,gcbc")
    parser.add_argument("--pixel-root", type=Path, help="a play dataset with both 128 px cameras: also time "
                        "configs/lmp_pixels.json on the CPU (batch 8) to see whether it is data-bound")
    parser.add_argument("--pixel-repo-id", default="local/lfp_play_pixels")
    parser.add_argument("--out", type=Path, default=Path("results/training/throughput.json"))
    parser.add_argument("--readme", type=Path, default=Path("docs/benchmarks.md"))
    args = parser.parse_args()
    result = {}
    for policy in args.policies.split(","):
        for name, entry in (("lerobot-train", ["lerobot-train"]), ("lerobot-lfp train", ["lerobot-lfp", "train"])):
            result[f"{policy} / {name}"] = run(entry, f"{policy}_state", args.root, args.repo_id, args.steps,
                                               args.batch_size)
            print(policy, name, result[f"{policy} / {name}"], flush=True)
    if args.pixel_root:
        key = "lmp pixels (CPU, batch 8) / lerobot-lfp train"
        result[key] = run(["lerobot-lfp", "train"], "lmp_pixels", args.pixel_root, args.pixel_repo_id, 6, 8,
                          "--policy.device=cpu")
        print(key, result[key], flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"steps": args.steps, "batch_size": args.batch_size, "runs": result}, indent=2)
                        + "\n")
    lines = ["| policy / entry point | optimizer steps/s | windows/s | data-loading share of a step |",
             "|---|---|---|---|"]
    lines += [f"| {k} | {v['steps_per_s']} | {v['windows_per_s']} | {100 * v['data_fraction']:.0f}% |"
              for k, v in result.items()]
    update_block(args.readme, "throughput", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
