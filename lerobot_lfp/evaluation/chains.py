"""Chains of five goals (`--env.task=chain`), evaluated with LeRobot's rollout and reported as CALVIN does.

Each chain is one LeRobot episode: the env swaps in the next goal when the current subtask's oracle fires, gives a
reward of 1 per finished subtask and ends the episode at the first subtask that runs out of steps. So the episode's
`sum_reward` is the chain's length, the number of subtasks done in a row. Reported: the share of chains with at
least 1..5 subtasks done (95% Wilson intervals), the average length with a 95% t-interval, and each task's success
where it came up inside a chain (attempted: reached in the chain; done: finished there).

A policy that samples at run time (lmp's plans, a sampled mixture head, mpc's planner) gives each chain a different
length on another random stream: on the same 100 validation chains, lmp's 30,000-step checkpoint of the state study
averages 2.77 on one stream and 3.22 on another (docs/evaluation.md#chains). `rng_streams=K` runs the same chains K
times, stream r seeding the policy's draws with `seed + r * RNG_STREAM_STRIDE` (stream 0 is the one-stream run), and
reports the mean over all runs with a t-interval over the chains' own means: the chains are the sample, the streams
only average out the policy's draws. A policy that draws nothing runs one stream (the others would repeat it).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from lerobot_lfp.envs.chains import CHAIN_LENGTH
from lerobot_lfp.evaluation.stats import wilson_interval

CHAIN_TASK = "chain"
RNG_STREAM_STRIDE = 100_003  # stream r seeds the policy's draws with seed + r * this (chain cases keep their seeds)


def mean_interval(values: list[float], confidence: float = 0.95) -> tuple[float, float]:
    """Student-t interval of the mean (a single value or no spread: the value itself)."""
    from scipy import stats

    x = np.asarray(values, dtype=np.float64)
    if len(x) == 0:
        raise ValueError("no chains to report")
    mean = float(x.mean())
    if len(x) < 2 or float(x.std()) == 0.0:
        return mean, mean
    lo, hi = stats.t.interval(confidence, len(x) - 1, loc=mean, scale=stats.sem(x))
    return float(lo), float(hi)


def chain_report(lengths: list[int], chain_tasks: list[tuple[str, ...]], streams: int = 1) -> dict:
    """`lengths[i]`: subtasks run i finished in a row; `chain_tasks[i]`: its five tasks in order.

    With `streams` K > 1 the runs are the same chains K times, stream after stream (run i is chain i % n of stream
    i // n). Shares, per-task counts and the average pool every run ("chains" in `at_least` then counts runs); the
    intervals of the average and of the shares are t-intervals over the chains' own means across the streams (a
    chain's K runs are not independent cases), and the per-task intervals are left out (None)."""
    if len(lengths) != len(chain_tasks) or not lengths:
        raise ValueError(f"need one length per chain, got {len(lengths)} lengths for {len(chain_tasks)} chains")
    if streams < 1 or len(lengths) % streams:
        raise ValueError(f"{len(lengths)} runs do not split into {streams} streams of the same chains")
    bad = [n for n in lengths if not 0 <= n <= CHAIN_LENGTH]
    if bad:
        raise ValueError(f"chain lengths must be in 0..{CHAIN_LENGTH}, got {bad}")
    n = len(lengths)
    per_stream = np.asarray(lengths, dtype=np.float64).reshape(streams, -1)
    if any(tuple(chain_tasks[i]) != tuple(chain_tasks[i % per_stream.shape[1]]) for i in range(n)):
        raise ValueError("each stream must run the same chains in the same order")
    at_least = {}
    for k in range(1, CHAIN_LENGTH + 1):
        hits = sum(length >= k for length in lengths)
        lo, hi = (wilson_interval(hits, n) if streams == 1
                  else mean_interval((per_stream >= k).mean(axis=0).tolist()))
        at_least[str(k)] = {"share": hits / n, "chains": hits, "ci95": [lo, hi]}
    attempted: dict[str, int] = {}
    done: dict[str, int] = {}
    for length, tasks in zip(lengths, chain_tasks, strict=True):
        for k, task in enumerate(tasks[: min(length + 1, CHAIN_LENGTH)]):
            attempted[task] = attempted.get(task, 0) + 1
            done[task] = done.get(task, 0) + int(k < length)
    per_task = {t: {"success": done[t] / attempted[t], "done": done[t], "attempted": attempted[t],
                    "ci95": list(wilson_interval(done[t], attempted[t])) if streams == 1 else None}
                for t in sorted(attempted)}
    lo, hi = mean_interval(per_stream.mean(axis=0).tolist())
    report = {"chains": per_stream.shape[1], "average_length": float(np.mean(lengths)),
              "average_length_ci95": [lo, hi], "at_least": at_least, "per_task": per_task,
              "lengths": [int(x) for x in lengths]}
    if streams > 1:
        report |= {"rng_streams": streams, "runs": n,
                   "stream_average_lengths": [float(x) for x in per_stream.mean(axis=1)]}
    return report


def samples_at_run_time(policy) -> bool:
    """Whether the policy draws random numbers when it acts (another stream would change its chains): its own
    `samples_at_run_time`; a policy that does not say is taken to draw (extra streams cost time, not truth)."""
    return bool(getattr(policy, "samples_at_run_time", True))


def chain_markdown(report: dict, title: str) -> str:
    lo, hi = report["average_length_ci95"]
    streams = report.get("rng_streams", 1)
    over = "" if streams == 1 else (f" x {streams} random streams of the policy's draws (stream averages "
                                    + " / ".join(f"{x:.2f}" for x in report["stream_average_lengths"]) + ")")
    lines = [f"### {title}", "", f"Average length **{report['average_length']:.2f}** of {CHAIN_LENGTH} "
             f"(95% CI {lo:.2f}-{hi:.2f}, {report['chains']} chains{over}).", "",
             "| tasks done in a row | " + " | ".join(f">= {k}" for k in range(1, CHAIN_LENGTH + 1)) + " |",
             "|---|" + "---|" * CHAIN_LENGTH,
             "| share of chains | " + " | ".join(f"{100 * report['at_least'][str(k)]['share']:.0f}%"
                                               for k in range(1, CHAIN_LENGTH + 1)) + " |", "",
             "| task (inside chains) | done / attempted | success |", "|---|---|---|"]
    for task, r in report["per_task"].items():
        lines.append(f"| {task} | {r['done']} / {r['attempted']} | {100 * r['success']:.0f}% |")
    return "\n".join(lines) + "\n"


def evaluate_chains(loaded, env_cfg, n_chains: int, *, seed: int = 0, batch_size: int = 10,
                    videos_dir: Path | None = None, videos: int = 0, recorder=None, progress: bool = False,
                    rng_streams: int = 1) -> dict:
    """Run chain cases seed..seed+n_chains-1 of `env_cfg.split` through LeRobot's `eval_policy`, on `rng_streams`
    random streams of the policy's draws (one for a policy that draws nothing; videos and recording: stream 0).

    `env_cfg.episode_length` is the step limit per subtask. Returns LeRobot's eval_info fields for the one "chain"
    task plus "chains" (`chain_report`).
    """

    from lerobot.envs.factory import make_env_pre_post_processors
    from lerobot.utils.random_utils import set_seed

    from lerobot_lfp.envs.chains import chain_case
    from lerobot_lfp.evaluation.runner import (
        SINGLE_TASK_TYPES,
        check_env_matches_policy,
        make_task_env,
        run_eval_policy,
    )

    if n_chains < 1:
        raise ValueError(f"the number of chains must be >= 1, got {n_chains}")
    if loaded.config.type in SINGLE_TASK_TYPES:
        raise ValueError(f"a {loaded.config.type} policy does one task; chains need a goal- or task-conditioned "
                         "policy (lmp, gcbc, mtbc, mpc)")
    if env_cfg.task != CHAIN_TASK:
        raise ValueError(f"chains run on --env.task={CHAIN_TASK}, got {env_cfg.task!r}")
    check_env_matches_policy(loaded.config, env_cfg)
    if rng_streams < 1:
        raise ValueError(f"rng_streams must be >= 1, got {rng_streams}")
    streams = rng_streams if samples_at_run_time(loaded.policy) else 1
    env_pre, env_post = make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=loaded.config)
    start = time.time()
    episodes, info = [], {}
    for r in range(streams):
        set_seed(seed + r * RNG_STREAM_STRIDE)
        env = make_task_env(env_cfg, CHAIN_TASK, min(batch_size, n_chains), None, recorder if r == 0 else None,
                            loaded.policy)
        try:
            run = run_eval_policy(loaded, env, env_pre, env_post, n_chains, seed, videos if r == 0 else 0,
                                  videos_dir)
        finally:
            env.close()
        info = info or run
        episodes += run["per_episode"]
        if progress and streams > 1:
            print(f"  stream {r}: average length {np.mean([e['sum_reward'] for e in run['per_episode']]):.2f}",
                  flush=True)
    lengths = [int(round(e["sum_reward"])) for e in episodes]
    tasks = [chain_case(int(e["seed"]), env_cfg.split).tasks for e in episodes]
    report = chain_report(lengths, tasks, streams)
    if progress:
        print(f"  {n_chains} chains: average length {report['average_length']:.2f}", flush=True)
    overall = {"pc_success": 100 * report["at_least"][str(CHAIN_LENGTH)]["share"], "n_episodes": len(episodes),
               "avg_sum_reward": report["average_length"], "eval_s": time.time() - start}
    per_task = [{"task_group": "playground", "task_id": 0, "task": CHAIN_TASK,
                 "metrics": {"lengths": lengths, "seeds": [e["seed"] for e in episodes],
                             "video_paths": info.get("video_paths", [])}}]
    return {"per_task": per_task, "per_group": {"playground": dict(overall)}, "overall": overall, "chains": report}

