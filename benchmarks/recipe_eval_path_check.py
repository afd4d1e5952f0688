"""Is the evaluation path what separates gcbc from the plain reference MLP? One gcbc trained as
`recipe_trials.py` trains it, scored twice on the same validation episodes: by `evaluation.runner.evaluate`
(what every trial and `lerobot-lfp eval` use) and by the reference's own loop (`gc_mlp_reference.py`'s: reset,
step, stop at success). The same number twice clears the evaluation path (results/recipe/README.md, eighth session:
47.9% and 47.9%).

    .venv/bin/python benchmarks/recipe_eval_path_check.py --steps 3000 --cases 8
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
from recipe_trials import build, simulate, train, validate  # noqa: E402

# The settings of the README's figure, pinned (the play defaults changed after it ran): the reference's inputs,
# learning rate, standardised targets and goal mix, one uniformly drawn step a window, goal - state unscaled.
SETTINGS = dict(loss_steps=1, loss_step_position="uniform", state_embedding_dim=0, optimizer_lr=1e-3,
                relative_targets="standard", continuous_loss_weight=1.0, short_window_share=0.5,
                standardise_goal_difference=False)
EPISODE_STEPS = 300  # the env's and the study's episode length


def direct_loop(policy, pre, post, tasks: list[str], cases: int) -> dict[str, float]:
    """The reference's evaluation loop: episode seeds 0.. of split 'val', task = TASKS[seed % 18]."""
    from lerobot_lfp.envs.controller import ACTION_HIGH, ACTION_LOW
    from lerobot_lfp.envs.playground_env import PlaygroundEnv

    env = PlaygroundEnv(task="all", cameras=(), split="val")
    policy.eval()
    per: dict[str, list[bool]] = {t: [] for t in tasks}
    for seed in range(len(tasks) * cases):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        goal = torch.tensor(obs["robot_state"]["goal_state"], dtype=torch.float32)
        success = False
        for _ in range(EPISODE_STEPS):
            batch = {"observation.state": torch.tensor(obs["agent_pos"], dtype=torch.float32),
                     "observation.robot_state": {"goal_state": goal}}
            with torch.no_grad():
                action = post(policy.select_action(pre(batch)))
            obs, _, terminated, _, _ = env.step(np.clip(action[0].numpy(), ACTION_LOW, ACTION_HIGH))
            if terminated:
                success = True
                break
        per[tasks[seed % len(tasks)]].append(success)
    return {t: float(np.mean(v)) for t, v in per.items()}


def main() -> None:
    from lerobot_lfp.envs.tasks import TASKS

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--cases", type=int, default=8, help="validation cases per task")
    p.add_argument("--play-minutes", type=int, default=60)
    p.add_argument("--batch-size", type=int, default=256)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(a.seed)
    np.random.seed(a.seed)
    states, actions = simulate("play", a.play_minutes, 0)
    _, policy, pre, post, windows = build("gcbc", SETTINGS, states, actions, None)
    train(policy, pre, windows, a.steps, a.batch_size, a.seed)
    tasks = list(TASKS)
    print(f"evaluate(): {validate(policy, pre, post, tasks, a.cases, 0)['average']:.3f}", flush=True)
    per = direct_loop(policy, pre, post, tasks, a.cases)
    print(f"direct loop: {np.mean(list(per.values())):.3f}", {t: round(v, 3) for t, v in per.items()})


if __name__ == "__main__":
    main()
