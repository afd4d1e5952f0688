"""`lerobot-lfp viz rollout`: run a trained policy on one playground task and record it with rerun.

The policy and its processors load as lerobot-eval loads them (`--policy.path`: a `pretrained_model` folder or a
Hub id), and each step follows lerobot-eval's rollout: `preprocess_observation` -> task string -> preprocessor ->
`select_action` -> postprocessor -> `env.step`, on a one-env `SyncVectorEnv`. The env's cameras are the policy's
image features; a state-only policy gets a state-only env, and `render_size` renders the static camera (and the
goal, rebuilt from the goal state) for the human only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class RolloutSummary:
    task: str
    seed: int
    steps: int
    success: bool
    replans: int
    save: Path | None


class HumanView:
    """Renders the static camera of a state-only env for the recording (never shown to the policy)."""

    def __init__(self, model, size: int) -> None:
        import mujoco

        from lerobot_lfp.envs.scene import Scene

        self.renderer = mujoco.Renderer(model, size, size)
        self.goal_scene = Scene()
        self.goal_renderer = mujoco.Renderer(self.goal_scene.model, size, size)

    def render(self, data) -> dict[str, np.ndarray]:
        self.renderer.update_scene(data, "static")
        return {"static": self.renderer.render().copy()}

    def render_goal(self, goal_state: np.ndarray) -> dict[str, np.ndarray]:
        from lerobot_lfp.viz.state_scene import set_scene_from_state

        set_scene_from_state(self.goal_scene, goal_state)
        self.goal_renderer.update_scene(self.goal_scene.data, "static")
        return {"goal_static": self.goal_renderer.render().copy()}

    def close(self) -> None:
        self.renderer.close()
        self.goal_renderer.close()


def _first(obs: dict) -> dict:
    """Row 0 of a vector env's batched observation."""
    return {k: _first(v) if isinstance(v, dict) else np.asarray(v)[0] for k, v in obs.items()}


def record_rollout(policy_path: str, task: str, rec, seed: int = 0, perturbation: float = 0.0, split: str = "test",
                   max_steps: int = 300, render_size: int = 256, device: str | None = None,
                   save: Path | None = None) -> RolloutSummary:
    """Run one episode of `task` from test case `seed` and log it into `rec`."""
    import gymnasium as gym
    import torch
    from lerobot.envs.utils import preprocess_observation
    from lerobot.utils.random_utils import set_seed

    from lerobot_lfp.envs.playground_env import PlaygroundEnv, check_env_task
    from lerobot_lfp.evaluation.runner import load_policy, policy_cameras
    from lerobot_lfp.lerobot_compat import add_env_task
    from lerobot_lfp.viz.rollout_recorder import RolloutRecorder

    if check_env_task(task) == "play":
        raise ValueError("task 'play' has no goal to reach; pick one of the 18 tasks or 'all'")
    if max_steps < 1:
        raise ValueError(f"--max-steps must be >= 1, got {max_steps}")
    loaded = load_policy(policy_path, device)
    policy, pre, post = loaded.policy, loaded.preprocessor, loaded.postprocessor
    cameras, size = policy_cameras(policy.config)
    env = gym.vector.SyncVectorEnv([lambda: PlaygroundEnv(task=task, cameras=cameras, image_size=size or 128,
                                                          max_episode_steps=max_steps, perturbation=perturbation,
                                                          split=split)])
    inner: PlaygroundEnv = env.envs[0].unwrapped
    human = HumanView(inner.scene.model, render_size) if not cameras and render_size > 0 else None
    recorder = RolloutRecorder(rec, scene=inner.scene)

    def for_log(obs: dict, goal: dict | None = None) -> dict:
        one = _first(obs)
        if human is not None:
            one["pixels"] = {**human.render(inner.scene.data), **(goal or {})}
        return one

    set_seed(seed)  # the plan and the actions are sampled: the same seed replays the same rollout
    policy.reset()
    observation, _ = env.reset(seed=[seed])
    goal_state = _first(observation)["robot_state"]["goal_state"]
    goal_images = human.render_goal(goal_state) if human is not None else None
    recorder.start_episode(for_log(observation, goal_images), task=inner.current_task)
    success, steps, replans, last_plan = False, 0, 0, None
    while steps < max_steps:
        steps += 1
        batch = add_env_task(env, preprocess_observation(observation))
        batch = pre(batch)
        with torch.inference_mode():
            action = post(policy.select_action(batch))
        action_np = action.to("cpu").numpy()
        plan = getattr(policy, "last_plan", None)
        if plan is not None and plan is not last_plan:
            replans += 1
            last_plan = plan
        observation, _, terminated, truncated, info = env.step(action_np)
        step_info = {"is_success": bool(np.asarray(info.get("is_success", [False]))[0]), "task": inner.current_task}
        recorder.log_step(action_np[0], for_log(observation), step_info, plan=plan)
        success = step_info["is_success"]
        if terminated[0] or truncated[0]:
            break
    recorder.end_episode(success)
    if human is not None:
        human.close()
    env.close()
    return RolloutSummary(task=inner.current_task, seed=seed, steps=steps, success=success, replans=replans,
                          save=save)
