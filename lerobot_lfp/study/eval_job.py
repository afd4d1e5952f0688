"""One evaluation job of the study, run in its own process: pick a checkpoint on validation cases, then
evaluate it on the seeded test cases at each start perturbation.

    python -m lerobot_lfp.study.eval_job SPECS.json OUT.json

SPECS: a list of specs (or one), each {"name", "candidates": [pretrained_model dirs], "tasks": [...],
"env": {PlaygroundEnvConfig fields}, "val_episodes", "test_episodes", "perturbations", "perturbed_episodes",
"batch_size", "record_actions", "videos_dir", "seed"} and optionally "scene_goals": {goal kind: test cases}, the
scene goals the chosen checkpoint is also evaluated on (`envs.scene_goals`: "withdrawn", cases per task; "compound",
cases in all), unperturbed.
Selection never sees the test cases (split "val" has its own seeds).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path


def _env(spec: dict, split: str, perturbation: float, goals: str = "standard"):
    from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig

    return PlaygroundEnvConfig(split=split, perturbation=perturbation, goals=goals, **spec["env"])


def select(spec: dict, progress: bool = True) -> tuple[str, list[dict]]:
    """The candidate with the best validation success (ties: the later checkpoint)."""
    from lerobot_lfp.evaluation.runner import evaluate, load_policy

    cands = spec["candidates"]
    if len(cands) == 1 or spec["val_episodes"] < 1:
        return cands[-1], []
    scores = []
    for path in cands:
        r = evaluate(load_policy(path), _env(spec, "val", 0.0), spec["tasks"], spec["val_episodes"],
                     seed=spec["seed"], batch_size=spec["batch_size"])
        scores.append({"checkpoint": path, "val_success": r["report"]["average"]["success"]})
        if progress:
            print(f"[{spec['name']}] val {path}: {100 * scores[-1]['val_success']:.1f}%", flush=True)
    return cands[best_index([s["val_success"] for s in scores])], scores


def best_index(val_success: list[float]) -> int:
    """The index of the best validation success, the later one among equals. Successes are averages of per-task
    rates, so the same number of successes can differ in the last bits with the order of the sum (0.8703703703703705
    against 0.8703703703703703 for 94 of 108 episodes each, and the earlier checkpoint would win the tie): compare
    them rounded."""
    if not val_success:
        raise ValueError("no validation results to choose a checkpoint from")
    return max(range(len(val_success)), key=lambda i: (round(val_success[i], 9), i))


def run(spec: dict) -> dict:
    from lerobot_lfp.evaluation.runner import evaluate, load_policy

    t0 = time.time()
    chosen, val = select(spec)
    loaded = load_policy(chosen)
    out = {"name": spec["name"], "checkpoint": chosen, "validation": val, "test": {}}
    for p in spec["perturbations"]:
        n = spec["test_episodes"] if p == 0 else spec["perturbed_episodes"]
        first = p == spec["perturbations"][0]
        r = evaluate(loaded, _env(spec, "test", p), spec["tasks"], n, seed=spec["seed"],
                     batch_size=spec["batch_size"], record_actions=first and spec.get("record_actions", False),
                     videos_dir=Path(spec["videos_dir"]) if first and spec.get("videos_dir") else None,
                     videos_per_task=1 if first and spec.get("videos_dir") else 0)
        out["test"][f"{p:.2f}"] = {"report": r["report"], "retries": r.get("retries")}
        print(f"[{spec['name']}] test, perturbation {p:.2f} m: {100 * r['report']['average']['success']:.1f}%",
              flush=True)
    for goals, n in (spec.get("scene_goals") or {}).items():
        out.setdefault("scene_goals", {})[goals] = scene_goal_result(loaded, spec, goals, n)
    if loaded.config.type == "mpc":  # planning's cost a control step, on this machine, one env
        out["planning_ms_per_step"] = loaded.policy.planning_ms(spec["tasks"][0])
    out["eval_s"] = time.time() - t0
    return out


def scene_goal_result(loaded, spec: dict, goals: str, n: int) -> dict:
    """The chosen checkpoint on `n` test cases of scene goals `goals` (per task; compound: in all), unperturbed."""
    from lerobot_lfp.evaluation.runner import evaluate, tasks_for

    t0 = time.time()
    r = evaluate(loaded, _env(spec, "test", 0.0, goals), tasks_for(loaded.config, "all", goals), n,
                 seed=spec["seed"], batch_size=spec["batch_size"])
    print(f"[{spec['name']}] test, {goals} goals: {100 * r['report']['average']['success']:.1f}%", flush=True)
    return {"report": r["report"], "compound": r.get("compound"), "eval_s": time.time() - t0}


def run_job_main(argv: list[str] | None, usage: str, run_specs) -> int:
    """`python -m <job> SPECS.json OUT.json`: run_specs(list of specs) -> result, written atomically to OUT.json,
    which is the job's marker (present only when complete)."""
    import torch

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(usage, file=sys.stderr)
        return 2
    specs = json.loads(Path(args[0]).read_text())
    specs = specs if isinstance(specs, list) else [specs]
    torch.set_num_threads(int(specs[0].get("threads", 1)))
    result = run_specs(specs)
    tmp = Path(args[1]).with_suffix(".tmp")
    tmp.write_text(json.dumps(result, indent=2) + "\n")
    tmp.replace(args[1])
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_job_main(argv, __doc__, lambda specs: [run(spec) for spec in specs])


if __name__ == "__main__":
    sys.exit(main())
