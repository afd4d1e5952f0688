"""One chain evaluation of the study, in its own process: the checkpoint its single-task evaluation chose on
validation cases, on the seeded test chains (CALVIN's protocol, `evaluation.chains`).

    python -m lerobot_lfp.study.chain_job SPEC.json OUT.json

SPEC: {"name", "eval_json" (that policy's eval_job output: its chosen checkpoint), "env": {PlaygroundEnvConfig
fields}, "chains", "rng_streams" (random streams of a sampling policy's draws, default 1), "batch_size", "seed",
"threads", "videos_dir", "rerun"}.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path


def run(spec: dict) -> dict:
    from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig
    from lerobot_lfp.evaluation.chains import evaluate_chains
    from lerobot_lfp.evaluation.runner import load_policy

    t0 = time.time()
    checkpoint = json.loads(Path(spec["eval_json"]).read_text())[0]["checkpoint"]
    env_cfg = PlaygroundEnvConfig(task="chain", split="test", **spec["env"])
    from lerobot_lfp.viz.rollout_recorder import recording_to

    videos = Path(spec["videos_dir"]) if spec.get("videos_dir") else None
    with recording_to(spec.get("rerun"), f"lerobot_lfp_chains_{spec['name']}") as recorder:
        r = evaluate_chains(load_policy(checkpoint), env_cfg, spec["chains"], seed=spec["seed"],
                            batch_size=spec["batch_size"], videos_dir=videos, videos=1 if videos else 0,
                            recorder=recorder, rng_streams=spec.get("rng_streams", 1))
    report = r["chains"]
    over = f" over {report['rng_streams']} random streams" if "rng_streams" in report else ""
    print(f"[{spec['name']}] {report['chains']} test chains: average length {report['average_length']:.2f}{over}",
          flush=True)
    return {"name": spec["name"], "checkpoint": checkpoint, "chains": report, "eval_s": time.time() - t0}


def main(argv: list[str] | None = None) -> int:
    from lerobot_lfp.study.eval_job import run_job_main

    return run_job_main(argv, __doc__, lambda specs: run(specs[0]))


if __name__ == "__main__":
    sys.exit(main())
