"""A gym wrapper that records the first seeded episode it runs into a rerun recording.

`lerobot-lfp eval --rerun` and `lerobot-lfp viz rollout` both record through it: it sits on env 0 of a task's
vector env inside `runner.evaluate`, so the recorded episode is one of LeRobot's own rollouts, with the policy's
latest re-plan (lmp) read from `policy.last_plan` at each step. With `human_view_size` > 0, an env without cameras
also gets the static camera and the goal rendered into the recording, for the human only: the policy never sees
them.
"""

from __future__ import annotations

import numpy as np

from lerobot_lfp.envs.task_wrapper import ExposeTask


class HumanView:
    """Renders the static camera of a state-only env and of its goal (rebuilt from the goal state)."""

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


class RerunLog(ExposeTask):
    def __init__(self, env, recorder, policy=None, human_view_size: int = 0) -> None:
        super().__init__(env)
        self.recorder = recorder
        self.policy = policy
        self._recording = False
        self._done = False
        inner = env.unwrapped
        self._human = (HumanView(inner.scene.model, human_view_size)
                       if human_view_size > 0 and not inner.cameras else None)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        if seed is not None and not self._done:
            goal = None
            if self._human is not None:
                goal = self._human.render_goal(np.asarray(obs["robot_state"]["goal_state"]))
            self.recorder.start_episode(self._for_log(obs, goal), task=self.task_description)
            self._recording = True
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self._recording:
            self.recorder.log_step(action, self._for_log(obs), info, plan=getattr(self.policy, "last_plan", None))
            if terminated or truncated:
                self.recorder.end_episode(bool(info.get("is_success", False)))
                self._recording, self._done = False, True
        return obs, reward, terminated, truncated, info

    def close(self):
        if self._human is not None:
            self._human.close()
            self._human = None
        return super().close()

    def _for_log(self, obs: dict, goal: dict | None = None) -> dict:
        """The observation as recorded: the policy's own, plus the human view where there is one."""
        if self._human is None:
            return obs
        return {**obs, "pixels": {**self._human.render(self.env.unwrapped.scene.data), **(goal or {})}}
