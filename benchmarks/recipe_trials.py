"""One recipe trial: train a policy type on play or demos in this process, score it on validation cases.

The same pieces `lerobot-lfp train` and `lerobot-lfp eval` use (the policy classes, their processors,
`InMemoryWindows`, `evaluation.runner.evaluate` on `--env.split=val` cases), without lerobot-train's
start-up, so a trial of a few thousand steps takes minutes. Data is simulated once per (kind, size, seed)
and cached under `outputs/recipe/data/`.

    .venv/bin/python benchmarks/recipe_trials.py --policy bc --task grasp_lift --steps 2000 \
        --set action_space=relative gripper_head=binary action_head=mse
    .venv/bin/python benchmarks/recipe_trials.py --policy gcbc --play-minutes 60 --tasks all --cases 3

Each run appends one JSON line (arguments, validation success per task, loss, seconds) to `--log`.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import time
from pathlib import Path

import numpy as np

DATA_DIR = Path("outputs/recipe/data")


def _episode(spec):
    from lerobot_lfp.data.collect import _run_spec

    _, frames, _ = _run_spec(spec)
    return frames["observation.state"], frames["action"]


def simulate(kind: str, amount: int, seed: int, task: str = "", noise: float = 0.0,
             moving: float | None = None, clear: float | None = None) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Play (amount = minutes, 3-minute sessions; `noise`: collect.ExecutionNoise's std) or demos of one task
    (amount = demos); cached .npz."""
    from lerobot_lfp.data.collect import demo_specs, play_specs

    tag = ((f"_noise{noise:g}" if noise else "") + (f"_moving{moving:g}" if noise and moving is not None else "")
           + (f"_clear{clear:g}" if noise and clear is not None else ""))
    path = DATA_DIR / f"{kind}_{task or 'all'}_{amount}_{seed}{tag}.npz"
    if path.exists():
        d = np.load(path, allow_pickle=True)
        return ([np.asarray(s, dtype=np.float32) for s in d["states"]],
                [np.asarray(x, dtype=np.float32) for x in d["actions"]])
    specs = (play_specs(amount, seed, 3.0, (), 128, noise=noise, noise_moving=moving,
                         noise_clear=clear) if kind == "play"
             else demo_specs([task], amount, seed, (), 128))
    with mp.get_context("fork").Pool(2) as pool:
        out = pool.map(_episode, specs)
    states, actions = [o[0] for o in out], [o[1] for o in out]
    path.parent.mkdir(parents=True, exist_ok=True)
    boxed = np.empty((2, len(states)), dtype=object)
    boxed[0, :], boxed[1, :] = states, actions  # ragged-safe: equal lengths must not become one 3-D array
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")  # atomic: a parallel trial never reads half a file
    np.savez(tmp, states=boxed[0], actions=boxed[1])
    os.replace(tmp, path)
    return states, actions


def demos_of(tasks, demos: int, seed: int) -> tuple[list[np.ndarray], list[np.ndarray], list[str]]:
    """The cached demos of each task, one after the other: states, actions and each episode's task."""
    states, actions, episode_tasks = [], [], []
    for task in tasks:
        s_t, a_t = simulate("demo", demos, seed, task)
        states, actions, episode_tasks = states + s_t, actions + a_t, episode_tasks + [task] * len(s_t)
    return states, actions, episode_tasks


def recorded_episodes(root: Path) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Each episode's states and actions of a LeRobot dataset on disk (e.g. a study's data/play)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from lerobot_lfp.data.frames import read_frames

    meta = LeRobotDatasetMetadata("local/lfp_play", root=root)
    state, action, _ = read_frames(Path(root), meta)
    spans = list(zip(meta.episodes["dataset_from_index"], meta.episodes["dataset_to_index"], strict=True))
    return [state[i:j] for i, j in spans], [action[i:j] for i, j in spans]


def stats_of(x: np.ndarray) -> dict:
    return {"mean": x.mean(0), "std": x.std(0), "min": x.min(0), "max": x.max(0), "count": np.array([len(x)])}


def build(policy_type: str, overrides: dict, states: list[np.ndarray], actions: list[np.ndarray], task: str | None,
          episode_tasks: list[str] | None = None):
    """Policy, processors and windows, as lerobot-train would build them for this data.

    `episode_tasks`: each episode's task (mtbc's demos of every task); otherwise one task for all.
    """
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.configs.types import FeatureType, PolicyFeature

    import lerobot_lfp
    from lerobot_lfp.data.scene_changes import mix_short_windows, stream_horizons
    from lerobot_lfp.data.windows import InMemoryWindows
    from lerobot_lfp.envs.scene import STATE_NAMES
    from lerobot_lfp.policies.common.processor_lfp import make_lfp_pre_post_processors

    lerobot_lfp.register()
    cls = PreTrainedConfig.get_choice_class(policy_type)
    kwargs = dict(overrides)
    if policy_type == "bc" and task:
        kwargs.setdefault("task", task)
    cfg = cls(device="cpu", **kwargs)
    s_all, a_all = np.concatenate(states), np.concatenate(actions)
    cfg.input_features = {"observation.state": PolicyFeature(FeatureType.STATE, (s_all.shape[1],))}
    cfg.output_features = {"action": PolicyFeature(FeatureType.ACTION, (a_all.shape[1],))}
    stats = {"observation.state": stats_of(s_all), "action": stats_of(a_all)}
    from lerobot.policies.factory import get_policy_class

    policy = get_policy_class(policy_type)(cfg)
    pre, post = make_lfp_pre_post_processors(cfg, stats)
    lengths = np.array([len(s) for s in states])
    ends = np.cumsum(lengths)
    tasks = [task or "play"]
    frame_task_index = None
    if episode_tasks is not None:
        tasks = sorted(set(episode_tasks))
        frame_task_index = np.repeat([tasks.index(t) for t in episode_tasks], lengths)
    max_kappa = None
    if cfg.window_sampling == "scene_change":
        max_kappa = stream_horizons(s_all, ends - lengths, ends, STATE_NAMES, cfg.kappa_low, cfg.kappa_high)
        max_kappa = mix_short_windows(max_kappa, cfg.short_window_share, cfg.short_kappa_high)
    windows = InMemoryWindows(state=s_all, action=a_all, episode_from=ends - lengths, episode_to=ends,
                              tasks=tasks, frame_task_index=frame_task_index, kappa_low=cfg.kappa_low,
                              kappa_high=cfg.kappa_high,
                              window_frames=cfg.window_frames, seed=0, max_kappa=max_kappa)
    return cfg, policy, pre, post, windows


def train(policy, pre, windows, steps: int, batch_size: int, seed: int, log_every: int = 500,
          callbacks: dict | None = None, ema: float = 0.0) -> list[dict]:
    """lerobot-train's update, top to bottom: preprocess, forward, backward, clip, step, policy.update().

    `callbacks`: {step: fn()} run after that optimizer step (e.g. a validation), in training mode again after.
    `ema` > 0: an exponential moving average of the weights (this decay per step) is what the callbacks see and
    what the policy holds at the end (a trial of weight averaging; lerobot-train has none).
    """
    import torch

    cfg = policy.config
    opt_cfg = cfg.get_optimizer_preset()
    optimizer = opt_cfg.build(policy.parameters())  # LeRobot's own AdamConfig, as lerobot-train builds it
    scheduler = cfg.get_scheduler_preset()
    lr_scheduler = scheduler.build(optimizer, steps) if scheduler is not None else None
    gen = torch.Generator().manual_seed(seed)
    history = []
    params = list(policy.parameters())
    averaged = [q.detach().clone() for q in params] if ema > 0 else None

    def swap() -> None:  # exchange the trained weights and their average
        for q, a in zip(params, averaged, strict=True):
            tmp = q.data.clone()
            q.data.copy_(a)
            a.copy_(tmp)

    policy.train()
    for step in range(1, steps + 1):
        batch = pre(windows.sample_batch(batch_size, gen, with_images=False))
        loss, info = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), opt_cfg.grad_clip_norm)
        optimizer.step()
        if lr_scheduler is not None:
            lr_scheduler.step()
        if hasattr(policy, "update"):
            policy.update()
        if averaged is not None:
            with torch.no_grad():
                for q, a in zip(params, averaged, strict=True):
                    a.mul_(ema).add_(q.detach(), alpha=1 - ema)
        if step % log_every == 0 or step == steps:
            history.append({"step": step, **info})
        if callbacks and step in callbacks and step != steps:
            if averaged is not None:
                swap()
            callbacks[step]()
            if averaged is not None:
                swap()
            policy.train()
    if averaged is not None:
        swap()
    return history


def validate(policy, pre, post, tasks: list[str], cases: int, seed: int = 0) -> dict:
    from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig
    from lerobot_lfp.evaluation.runner import LoadedPolicy, evaluate

    env_cfg = PlaygroundEnvConfig(task=tasks[0] if len(tasks) == 1 else "all", cameras=[], split="val")
    policy.eval()
    out = evaluate(LoadedPolicy("in-memory", policy, pre, post), env_cfg, tasks, cases, seed=seed,
                   batch_size=min(cases, 10))
    report = out["report"]
    return {t: r["success"] for t, r in report["per_task"].items()} | {"average": report["average"]["success"]}


def parse_value(v: str):
    try:
        return json.loads(v)
    except json.JSONDecodeError:
        return v


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", required=True, choices=["bc", "gcbc", "lmp", "mtbc"])
    p.add_argument("--task", default="grasp_lift", help="bc: the task whose demos it learns")
    p.add_argument("--demos", type=int, default=100)
    p.add_argument("--play-minutes", type=int, default=60)
    p.add_argument("--play-noise", type=float, default=0.0,
                   help="play collected with this execution noise (m, lerobot_lfp.data.collect.ExecutionNoise)")
    p.add_argument("--play-noise-moving", type=float, default=None,
                   help="the noise only while the command moves at least this fast (m/frame; ExecutionNoise)")
    p.add_argument("--play-noise-clear", type=float, default=None,
                   help="the noise fades within 2x this distance (m) of the block and the handles (ExecutionNoise)")
    p.add_argument("--play-from-demos", action="store_true",
                   help="gcbc / lmp: learn from the expert demos of all 18 tasks (--demos each) as unlabelled episodes "
                        "instead of play: tells what the play data costs against the goal conditioning itself")
    p.add_argument("--play-root", type=Path, default=None,
                   help="gcbc / lmp: learn from this LeRobot play dataset (e.g. a study's data/play) instead of "
                        "simulating play")
    p.add_argument("--play-episodes", type=int, default=None,
                   help="--play-root: learn from its first N episodes only (the study's play-budget ablation: 10 "
                        "episodes of 3 min for its 30 minutes)")
    p.add_argument("--demo-tasks", default="all",
                   help="--play-from-demos: the tasks whose demos it learns from ('all' or comma-separated)")
    p.add_argument("--tasks", default=None, help="tasks to validate on: 'all' or comma-separated (default: --task)")
    p.add_argument("--cases", type=int, default=20, help="validation cases per task")
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--data-seed", type=int, default=None,
                   help="the simulated data's seed (default: --seed); set it to vary only the training seed")
    p.add_argument("--eval-seed", type=int, default=None,
                   help="the first validation case (default: --seed), cases eval_seed..eval_seed + cases - 1")
    p.add_argument("--set", nargs="*", action="extend", default=[], metavar="FIELD=VALUE",
                   help="policy config overrides (repeated --set flags add up)")
    p.add_argument("--variants", nargs="*", default=[], metavar="JSON",
                   help="run-time settings to validate the same trained policy under as well, e.g. "
                        "'{\"rnn_context\": 32}' (each a dict of config fields)")
    p.add_argument("--val-at", nargs="*", type=int, default=[],
                   help="also validate at these optimizer steps (a learning curve from one run)")
    p.add_argument("--ema", type=float, default=0.0,
                   help="validate (and save) an exponential moving average of the weights with this decay per step")
    p.add_argument("--save", type=Path, default=None,
                   help="also save the trained policy and its processors here (a checkpoint lerobot-lfp eval loads)")
    p.add_argument("--name", default="")
    p.add_argument("--log", default="outputs/recipe/trials.jsonl")
    a = p.parse_args()

    import torch

    from lerobot_lfp.envs.tasks import TASKS

    torch.set_num_threads(int(os.environ.get("TRIAL_THREADS", "1")))
    torch.manual_seed(a.seed)
    np.random.seed(a.seed)
    overrides = {k: parse_value(v) for k, v in (s.split("=", 1) for s in a.set)}
    on_play = a.policy in ("gcbc", "lmp")
    data_seed = a.seed if a.data_seed is None else a.data_seed
    eval_seed = a.seed if a.eval_seed is None else a.eval_seed
    t0 = time.time()
    episode_tasks = None
    if on_play and a.play_from_demos:
        states, actions, _ = demos_of(TASKS if a.demo_tasks == "all" else a.demo_tasks.split(","), a.demos, data_seed)
    elif on_play and a.play_root is not None:
        states, actions = recorded_episodes(a.play_root)
        if a.play_episodes is not None:
            if not 1 <= a.play_episodes <= len(states):
                raise SystemExit(f"--play-episodes {a.play_episodes}: {a.play_root} has {len(states)} episodes")
            states, actions = states[:a.play_episodes], actions[:a.play_episodes]
    elif on_play:
        states, actions = simulate("play", a.play_minutes, data_seed, noise=a.play_noise,
                                   moving=a.play_noise_moving, clear=a.play_noise_clear)
    elif a.policy == "mtbc":  # the demos of every task, each episode labelled with its task
        states, actions, episode_tasks = demos_of(TASKS, a.demos, a.seed)
    else:
        states, actions = simulate("demo", a.demos, a.seed, a.task)
    data_s = time.time() - t0
    cfg, policy, pre, post, windows = build(a.policy, overrides, states, actions,
                                            None if on_play or episode_tasks else a.task, episode_tasks)
    tasks = list(TASKS) if a.tasks == "all" else (a.tasks.split(",") if a.tasks else [a.task])
    curve = {}

    def validate_at(step: int):
        def run():
            curve[step] = validate(policy, pre, post, tasks, a.cases, eval_seed)["average"]
            print(f"  step {step}: average {100 * curve[step]:.1f}%", flush=True)
        return run

    t1 = time.time()
    history = train(policy, pre, windows, a.steps, a.batch_size, a.seed,
                    callbacks={s: validate_at(s) for s in a.val_at}, ema=a.ema)
    train_s = time.time() - t1
    if a.save is not None:
        policy.save_pretrained(a.save)
        pre.save_pretrained(a.save)
        post.save_pretrained(a.save)
    t2 = time.time()
    success = validate(policy, pre, post, tasks, a.cases, eval_seed)
    variants = {}
    for v in a.variants:
        changes = json.loads(v)
        saved = {k: getattr(cfg, k) for k in changes}
        for k, val in changes.items():
            setattr(cfg, k, val)
        variants[v] = validate(policy, pre, post, tasks, a.cases, eval_seed)
        for k, val in saved.items():
            setattr(cfg, k, val)
        print(f"  variant {v}: average {100 * variants[v]['average']:.1f}%", flush=True)
    curve[a.steps] = success["average"]
    row = {"name": a.name, "policy": a.policy, "set": overrides, "steps": a.steps, "batch_size": a.batch_size,
           "ema": a.ema,
           "data": (f"{a.demos} demos of each of {a.demo_tasks} tasks, unlabelled" if on_play and a.play_from_demos else
                    f"play from {a.play_root}" + (f", its first {a.play_episodes} episodes" if a.play_episodes else "")
                    if on_play and a.play_root is not None else
                    f"play {a.play_minutes} min" + (f", execution noise {a.play_noise:g} m" if a.play_noise else "")
                    + (f" while moving >= {a.play_noise_moving:g} m/frame" if a.play_noise_moving else "")
                    + (f", clear of contacts {a.play_noise_clear:g} m" if a.play_noise_clear else "")
                    if on_play else f"{a.demos} demos of "
                    + ("each task" if episode_tasks else a.task)), "seed": a.seed, "data_seed": data_seed,
           "eval_seed": eval_seed,
           "cases": a.cases, "val_success": success, "variants": variants, "curve": curve,
           "last": history[-1],
           "train_s": round(train_s, 1),
           "eval_s": round(time.time() - t2, 1), "data_s": round(data_s, 1)}
    Path(a.log).parent.mkdir(parents=True, exist_ok=True)
    with open(a.log, "a") as f:
        f.write(json.dumps(row) + "\n")
    print(json.dumps({k: row[k] for k in ("name", "policy", "set", "steps", "train_s")}),
          f"average {100 * success['average']:.1f}%", flush=True)


if __name__ == "__main__":
    main()
