"""The lecture's loop for `mpc`: plan toward goals, keep what happened, refit the model on play plus that, repeat.

Each round runs the planner on fresh `train`-split cases (never validation or test scenes), appends every
(state, action, next state) it saw to the data, fine-tunes the ensemble on windows drawn half from play and half from
everything the planner collected so far, and scores the refitted policy on the same validation cases. Round 0 is the
policy as trained on play alone. The model's own errors are where the planner goes (it seeks out what the model gets
wrong), so its rollouts are the data that should fix them.

    lerobot-lfp mpc-refit --policy-path outputs/mpc_state/checkpoints/last/pretrained_model \\
        --output-dir outputs/mpc_refit --rounds 3 --tasks open_drawer,close_drawer,close_sliding
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

COLLECT_SEED_OFFSET = 100  # train-split case indices used for collection start here (examples use the first ones)


def collect_rollouts(loaded, tasks: list[str], cases: int, first_case: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Run the policy on `cases` train-split cases of each task; each episode's raw states (T + 1, D) and actions."""
    from lerobot_lfp.evaluation.runner import policy_action, task_rollout_env

    episodes = []
    for task in tasks:
        cfg, venv, env_pre, env_post = task_rollout_env(loaded, task, cases, split="train")
        try:
            loaded.policy.reset()
            obs, _ = venv.reset(seed=list(range(first_case, first_case + cases)))
            states, actions = [[s] for s in np.asarray(obs["agent_pos"], dtype=np.float32)], [[] for _ in range(cases)]
            live = np.ones(cases, dtype=bool)
            for _ in range(cfg.episode_length):
                action = policy_action(loaded, venv, obs, env_pre, env_post)
                obs, _, terminated, truncated, _ = venv.step(action)
                for i in np.flatnonzero(live):  # a finished env resets itself: its next state belongs to no episode
                    actions[i].append(action[i].astype(np.float32))
                    if terminated[i] or truncated[i]:
                        live[i] = False
                    else:
                        states[i].append(np.asarray(obs["agent_pos"][i], dtype=np.float32))
                if not live.any():
                    break
        finally:
            venv.close()
        for s, a in zip(states, actions, strict=True):
            n = min(len(s), len(a))  # the last action's outcome is unseen when the episode ended on it
            if n >= 2:
                episodes.append((np.stack(s[:n]), np.stack(a[:n])))
    return episodes


def rollout_windows(episodes: list[tuple[np.ndarray, np.ndarray]], frames: int, count: int,
                    rng: np.random.Generator, like: dict) -> dict:
    """`count` raw windows of `frames` consecutive frames from the collected episodes, keyed like a play batch."""
    import torch

    usable = [e for e in episodes if len(e[0]) >= frames]
    if not usable:
        raise ValueError(f"no collected episode has {frames} frames (the model's windows); collect more steps")
    lengths = np.array([len(e[0]) - frames + 1 for e in usable])
    which = rng.choice(len(usable), count, p=lengths / lengths.sum())
    starts = rng.integers(0, lengths[which])
    state = np.stack([usable[w][0][s : s + frames] for w, s in zip(which, starts, strict=True)])
    action = np.stack([usable[w][1][s : s + frames] for w, s in zip(which, starts, strict=True)])
    out = {k: v[:count] if isinstance(v, torch.Tensor) else v for k, v in like.items()}
    out["observation.state"], out["action"] = torch.as_tensor(state), torch.as_tensor(action)
    for key in ("observation.state_is_pad", "action_is_pad"):
        out[key] = torch.zeros(count, frames, dtype=torch.bool)
    out["task"] = ["mpc rollout"] * count
    return out


def refit(policy, preprocessor, play, episodes, steps: int, batch_size: int, lr: float, seed: int) -> float:
    """Fine-tune the ensemble on half play windows, half collected ones; the last loss."""
    import torch

    rng = np.random.default_rng(seed)
    g = torch.Generator().manual_seed(seed)
    optimizer = torch.optim.Adam(policy.parameters(), lr=lr)
    half = batch_size // 2
    policy.train()
    loss = torch.zeros(())
    for _ in range(steps):
        raw = play.sample_batch(batch_size - half, g)
        mine = rollout_windows(episodes, policy.config.window_frames, half, rng, raw)
        batch = {k: (torch.cat([raw[k], mine[k]]) if isinstance(raw[k], torch.Tensor) else raw[k] + mine[k])
                 for k in ("observation.state", "action", "observation.state_is_pad", "action_is_pad", "task")}
        loss, _ = policy.forward(preprocessor(batch))
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), policy.config.optimizer_grad_clip_norm)
        optimizer.step()
    policy.eval()
    return float(loss.detach())


def run_loop(policy_path: str, output_dir: str, rounds: int, tasks: list[str], collect_cases: int, val_cases: int,
             refit_steps: int, batch_size: int = 64, lr: float = 3e-4, dataset_root: str | None = None,
             seed: int = 0) -> list[dict]:
    import torch

    from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig
    from lerobot_lfp.evaluation.runner import evaluate, load_policy
    from lerobot_lfp.policies.mpc.fit_goal_classifiers import play_windows, save_with_processors

    if rounds < 1 or collect_cases < 1 or val_cases < 1 or refit_steps < 1:
        raise ValueError(f"need rounds, collect_cases, val_cases and refit_steps >= 1; got {rounds}, "
                         f"{collect_cases}, {val_cases}, {refit_steps}")
    torch.manual_seed(seed)
    loaded = load_policy(policy_path, device="cpu")
    policy, cfg = loaded.policy, loaded.policy.config
    if cfg.type != "mpc":
        raise ValueError(f"the refit loop is for mpc policies; {policy_path} is a {cfg.type!r} policy")
    if cfg.pixels:
        raise ValueError(f"the refit loop collects states only; {policy_path} is a pixel mpc (image_keys="
                         f"{cfg.image_keys})")
    play = play_windows(loaded.path, dataset_root, cfg.window_frames, seed)
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    env_cfg = PlaygroundEnvConfig(task=tasks[0], cameras=[], split="val")

    def score() -> dict:
        policy.generator = torch.Generator().manual_seed(seed)
        report = evaluate(loaded, env_cfg, tasks, val_cases, seed=0, batch_size=val_cases)["report"]
        return {"val_success": report["average"]["success"],
                "per_task": {t: v["success"] for t, v in report["per_task"].items()}}

    rows, episodes = [], []
    t0 = time.time()
    rows.append({"round": 0, "collected_episodes": 0, "collected_frames": 0, **score(), "seconds": time.time() - t0})
    print(json.dumps(rows[-1]), flush=True)
    for r in range(1, rounds + 1):
        episodes += collect_rollouts(loaded, tasks, collect_cases, COLLECT_SEED_OFFSET + (r - 1) * collect_cases)
        loss = refit(policy, loaded.preprocessor, play, episodes, refit_steps, batch_size, lr, seed + r)
        rows.append({"round": r, "collected_episodes": len(episodes),
                     "collected_frames": int(sum(len(e[0]) for e in episodes)), "refit_loss": loss, **score(),
                     "seconds": time.time() - t0})
        print(json.dumps(rows[-1]), flush=True)
        (out / "rounds.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    save_with_processors(loaded, out / "pretrained_model")
    return rows


def add_parser(sub) -> None:
    p = sub.add_parser("mpc-refit", help="mpc's collect-refit loop: plan, append what happened, refit, repeat")
    p.add_argument("--policy-path", required=True)
    p.add_argument("--output-dir", required=True)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--tasks", default="open_drawer,close_drawer,close_sliding",
                   help="comma-separated task names collected on and scored on")
    p.add_argument("--collect-cases", type=int, default=4, help="train-split cases per task and round")
    p.add_argument("--val-cases", type=int, default=4, help="validation cases per task scored after each round")
    p.add_argument("--refit-steps", type=int, default=500)
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--dataset-root", default=None, help="the play dataset (default: the policy's own)")
    p.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> int:
    from lerobot_lfp.envs.tasks import check_task_name

    tasks = [check_task_name(t.strip()) for t in args.tasks.split(",") if t.strip()]
    rows = run_loop(args.policy_path, args.output_dir, args.rounds, tasks, args.collect_cases, args.val_cases,
                    args.refit_steps, args.batch_size, args.lr, args.dataset_root, args.seed)
    print("validation success by round: " + ", ".join(f"{r['round']}: {r['val_success']:.0%}" for r in rows))
    return 0
