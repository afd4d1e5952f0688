"""`lerobot-lfp viz rollout`: run a trained policy on one playground case and record it with rerun.

There is one rollout loop in the package, LeRobot's own (`lerobot-eval`'s `eval_policy`, run by
`evaluation.runner.evaluate`): this command evaluates one seeded case with a recorder on the env
(`evaluation.rerun_log.RerunLog`). The policy and its processors load as lerobot-eval loads them (`--policy.path`:
a `pretrained_model` folder or a Hub id); the env's cameras are the policy's image features. A state-only policy
gets a state-only env, and `render_size` renders the static camera (and the goal, rebuilt from the goal state) for
the human only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass
class RolloutSummary:
    task: str
    seed: int
    steps: int
    success: bool
    replans: int
    save: Path | None


def record_rollout(policy_path: str, task: str, rec, seed: int = 0, perturbation: float = 0.0, split: str = "test",
                   max_steps: int = 300, render_size: int = 256, device: str | None = None,
                   save: Path | None = None) -> RolloutSummary:
    """Run one episode of `task` from case `seed` of `split` and log it into `rec`."""
    from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig
    from lerobot_lfp.envs.playground_env import check_env_task
    from lerobot_lfp.evaluation.runner import evaluate, load_policy, policy_cameras
    from lerobot_lfp.viz.rollout_recorder import RolloutRecorder

    if check_env_task(task) == "play":
        raise ValueError("task 'play' has no goal to reach; pick one of the 18 tasks or 'all'")
    if max_steps < 1:
        raise ValueError(f"--max-steps must be >= 1, got {max_steps}")
    loaded = load_policy(policy_path, device)
    cameras, size = policy_cameras(loaded.config)
    env_cfg = PlaygroundEnvConfig(task=task, cameras=cameras, image_size=size, episode_length=max_steps,
                                  perturbation=perturbation, split=split)
    recorder = RolloutRecorder(rec)
    # The plan and the actions are sampled; evaluate seeds them with `seed`, so the same seed replays the rollout.
    out = evaluate(loaded, env_cfg, [task], 1, seed=seed, batch_size=1, recorder=recorder,
                   human_view_size=render_size)
    if not recorder.summaries:
        raise RuntimeError(f"the rollout of {task} seed {seed} was not recorded")
    s = recorder.summaries[-1]
    success = bool(out["per_task"][0]["metrics"]["successes"][0])
    return RolloutSummary(task=s["task"], seed=seed, steps=s["steps"], success=success, replans=s["replans"],
                          save=save)
