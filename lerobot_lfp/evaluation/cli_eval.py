"""`lerobot-lfp eval`: lerobot-eval's arguments, run per task, with per-task success and a 95% interval.

Stock `lerobot-eval --env.type=playground --env.task=all` works too (episode i runs case seed+i of task
TASKS[(seed+i) % 18]) but reports one pooled rate. This entry point parses the same `EvalPipelineConfig`,
evaluates `--eval.n_episodes` seeded cases *per task* (bc: only its own task) through LeRobot's `eval_policy`,
and writes `eval_info.json` (LeRobot's schema plus `report`) and `eval_tasks.md` into `--output_dir`.
`--rerun=FILE.rrd` (ours, not lerobot-eval's) also records the first episode of each task for rerun.

`--chains=N` (ours too) evaluates N chains of five goals instead (`--env.task=chain`, CALVIN's protocol; see
`evaluation.chains`): `eval_info.json` gets a `chains` report and `eval_chains.md` its tables, with a video (and,
with `--rerun`, a recording) of the first chain. `--env.episode_length` is then the step limit per subtask.
`--chain_streams=K` (ours) runs the same chains on K random streams of the policy's draws and reports their mean
(`evaluation.chains`: one chain evaluation of a policy that samples is noisy).

`--env.goals=withdrawn|compound` (a field of the env config) evaluates scene goals (`envs.scene_goals`): withdrawn
goals on the 15 tasks that have them, `--eval.n_episodes` cases each; compound goals as one "compound" task of
`--eval.n_episodes` cases, with `eval_info.json`'s `compound` report and its table (with a lamp, without, by pair of
parts) in `eval_tasks.md`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

VIDEOS_PER_TASK = 1


def _policy_path_arg(argv: list[str]) -> str | None:
    for i, a in enumerate(argv):
        if a.startswith("--policy.path="):
            return a.split("=", 1)[1]
        if a == "--policy.path" and i + 1 < len(argv):
            return argv[i + 1]
    return None


def _positive(arg: str, what: str) -> int:
    value = arg.split("=", 1)[1]
    if not value.isdigit() or int(value) < 1:
        raise ValueError(f"{arg!r}: expected {what}, an integer >= 1")
    return int(value)


def _pop_own_args(argv: list[str]) -> tuple[list[str], str | None, int | None, int]:
    """Take `--rerun=FILE.rrd`, `--chains=N` and `--chain_streams=K` (this command's own) out of lerobot-eval's
    arguments."""
    rest, path, chains, streams = [], None, None, None
    for a in argv:
        if a.startswith("--rerun="):
            path = a.split("=", 1)[1]
        elif a.startswith("--chains="):
            chains = _positive(a, "the number of chains")
        elif a.startswith("--chain_streams="):
            streams = _positive(a, "the number of random streams")
        else:
            rest.append(a)
    if streams is not None and chains is None:
        raise ValueError(f"--chain_streams={streams} needs --chains=N: streams repeat chains")
    return rest, path, chains, streams or 1


def run(cfg, rerun_path: str | None = None, chains: int | None = None, chain_streams: int = 1) -> dict:
    """Evaluate `cfg` (a lerobot EvalPipelineConfig) and write the results into its output_dir."""
    from lerobot_lfp.evaluation.runner import evaluate, load_policy, tasks_for
    from lerobot_lfp.evaluation.stats import report_markdown

    loaded = load_policy(cfg.policy.pretrained_path, device=str(cfg.policy.device or "cpu"), policy_cfg=cfg.policy)
    if chains is not None:
        return _run_chains(cfg, loaded, chains, rerun_path, chain_streams)
    tasks = tasks_for(loaded.config, cfg.env.task or "all", cfg.env.goals)
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    from lerobot_lfp.viz.rollout_recorder import recording_to

    with recording_to(rerun_path, "lerobot_lfp_eval") as recorder:
        result = evaluate(loaded, cfg.env, tasks, cfg.eval.n_episodes, seed=cfg.seed or 0,
                          batch_size=cfg.eval.batch_size, videos_dir=out / "videos",
                          videos_per_task=VIDEOS_PER_TASK, progress=True, recorder=recorder)
    (out / "eval_info.json").write_text(json.dumps(result, indent=2) + "\n")
    goals = "" if cfg.env.goals == "standard" else f"{cfg.env.goals} goals, "
    title = (f"{loaded.config.type} on {cfg.env.split} cases, {goals}perturbation {cfg.env.perturbation} m "
             f"(seeds {cfg.seed or 0}..{(cfg.seed or 0) + cfg.eval.n_episodes - 1} per task)")
    table = report_markdown(result["report"], title)
    if "compound" in result:
        from lerobot_lfp.evaluation.scene_goals import compound_markdown

        table += "\n" + compound_markdown(result["compound"], f"{loaded.config.type}: compound goals by kind")
    (out / "eval_tasks.md").write_text(table)
    a = result["report"]["average"]
    print(f"average over {a['tasks']} tasks: {100 * a['success']:.1f}% "
          f"(95% CI {100 * a['ci95'][0]:.1f}-{100 * a['ci95'][1]:.1f}%, {a['episodes']} episodes); "
          f"wrote {out / 'eval_info.json'}")
    return result


def _run_chains(cfg, loaded, chains: int, rerun_path: str | None, streams: int = 1) -> dict:
    from lerobot_lfp.evaluation.chains import CHAIN_TASK, chain_markdown, evaluate_chains

    if cfg.env.goals != "standard":
        raise ValueError(f"--chains gives each chain's own goals; got --env.goals={cfg.env.goals}")
    if cfg.env.task not in (CHAIN_TASK, "all"):  # "all" is the env's default: not a choice the user made
        raise ValueError(f"--chains runs --env.task={CHAIN_TASK}; got --env.task={cfg.env.task}")
    cfg.env.task = CHAIN_TASK
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    from lerobot_lfp.viz.rollout_recorder import recording_to

    with recording_to(rerun_path, "lerobot_lfp_eval_chains") as recorder:
        result = evaluate_chains(loaded, cfg.env, chains, seed=cfg.seed or 0, batch_size=cfg.eval.batch_size,
                                 videos_dir=out / "videos", videos=1, recorder=recorder, progress=True,
                                 rng_streams=streams)
    (out / "eval_info.json").write_text(json.dumps(result, indent=2) + "\n")
    title = (f"{loaded.config.type} on {chains} {cfg.env.split} chains (seeds {cfg.seed or 0}.."
             f"{(cfg.seed or 0) + chains - 1}, at most {cfg.env.episode_length} steps per subtask)")
    (out / "eval_chains.md").write_text(chain_markdown(result["chains"], title))
    r = result["chains"]
    over = f" x {r['rng_streams']} random streams" if "rng_streams" in r else ""
    print(f"average length {r['average_length']:.2f} of 5 (95% CI {r['average_length_ci95'][0]:.2f}-"
          f"{r['average_length_ci95'][1]:.2f}, {r['chains']} chains{over}); wrote {out / 'eval_info.json'}")
    return result


def main(argv: list[str] | None = None) -> int:
    from lerobot.configs import parser
    from lerobot.configs.eval import EvalPipelineConfig

    import lerobot_lfp
    from lerobot_lfp.evaluation.runner import check_policy_path

    args, rerun_path, chains, chain_streams = _pop_own_args(sys.argv[1:] if argv is None else argv)
    if rerun_path is not None and not rerun_path.endswith(".rrd"):
        raise ValueError(f"--rerun={rerun_path}: the recording file must end in .rrd")
    path = _policy_path_arg(args)
    if path is None:
        raise ValueError("--policy.path=<checkpoint dir or Hub id> is required")
    check_policy_path(path)
    lerobot_lfp.register()
    def entry(cfg):
        return run(cfg, rerun_path, chains, chain_streams)

    entry.__annotations__ = {"cfg": EvalPipelineConfig}  # parser.wrap reads the config class from here
    saved = sys.argv
    sys.argv = ["lerobot-eval", *args]
    try:
        parser.wrap()(entry)()
    finally:
        sys.argv = saved
    return 0
