"""One study policy trained again with another training seed on the same study's data, evaluated as the study
evaluates it (checkpoints chosen on the same validation cases, the same seeded test cases and chains), so a reader
sees how much of a study number is the training seed's draw.

The new work dir links the source study's `data/` and marks its collections done, then runs the study's own jobs
`train_<policy>`, `eval_<policy>` and `chains_<policy>` with the preset's seed replaced (the seed also seeds the
collections, which are not rerun; test and validation cases are seeded apart from it).

    .venv/bin/python benchmarks/study_training_seed.py --from outputs/reproduce/state \
        --work outputs/reproduce/state_lmp_seed1001 --policy lmp --seed 1001 [--no-perturbed] [--no-chains]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from lerobot_lfp.study.pipeline import Study
from lerobot_lfp.study.presets import get_preset


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--from", dest="source", type=Path, required=True, help="the study work dir whose data is used")
    p.add_argument("--work", type=Path, required=True, help="a new work dir")
    p.add_argument("--preset", default="state")
    p.add_argument("--policy", default="lmp", choices=["lmp", "gcbc", "mtbc"])
    p.add_argument("--seed", type=int, required=True, help="the training seed (the study's is the preset's seed)")
    p.add_argument("--no-perturbed", action="store_true", help="test cases from the standard starts only")
    p.add_argument("--no-chains", action="store_true")
    p.add_argument("--threads", type=int, default=None,
                   help="torch threads of the one job at a time (default: the preset's lanes x threads per lane)")
    a = p.parse_args()
    preset = get_preset(a.preset)
    if a.seed == preset.seed:
        raise ValueError(f"--seed {a.seed} is the preset's own training seed; pick another")
    data = a.source.resolve() / "data"
    if not data.is_dir():
        raise FileNotFoundError(f"{data} is not a study's data dir")
    # Its jobs run one after the other (each needs the one before), so the one lane gets the preset's threads.
    threads = a.threads or preset.lanes * preset.threads_per_lane
    preset = replace(preset, seed=a.seed, lanes=1, threads_per_lane=threads,
                     **({"perturbations": (0.0,)} if a.no_perturbed else {}))
    a.work.mkdir(parents=True, exist_ok=True)
    if not (a.work / "data").exists():
        (a.work / "data").symlink_to(data)
    (a.work / "markers").mkdir(exist_ok=True)
    for kind in ("play", "demos", "random"):
        (a.work / "markers" / f"collect_{kind}.done").write_text("linked from " + str(data) + "\n")
    study = Study(preset, a.work, a.work / "out")
    last = f"eval_{a.policy}" if a.no_chains else f"chains_{a.policy}"
    study.run(f"study_training_seed.py --seed {a.seed}", only=[last])
    result = json.loads(study.eval_out(a.policy).read_text())[0]
    print(json.dumps({"checkpoint": result["checkpoint"],
                      "test": {k: v["report"]["average"] for k, v in result["test"].items()}}, indent=1))
    if not a.no_chains:
        chains = json.loads(study.eval_out(f"chains_{a.policy}").read_text())["chains"]
        print("chains:", {k: chains[k] for k in ("average_length", "average_length_ci95")})


if __name__ == "__main__":
    main()
