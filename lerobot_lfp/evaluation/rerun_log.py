"""A gym wrapper that records the first seeded episode it runs into a rerun recording (`lerobot-lfp eval --rerun`).

It sits on env 0 of each task's vector env, so one episode per task lands in the file, with the policy's
latest re-plan (lmp) read from `policy.last_plan` at each step.
"""

from __future__ import annotations

from lerobot_lfp.envs.task_wrapper import ExposeTask


class RerunLog(ExposeTask):
    def __init__(self, env, recorder, policy=None) -> None:
        super().__init__(env)
        self.recorder = recorder
        self.policy = policy
        self._recording = False
        self._done = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        if seed is not None and not self._done:
            self.recorder.start_episode(obs, task=self.task_description)
            self._recording = True
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self._recording:
            self.recorder.log_step(action, obs, info, plan=getattr(self.policy, "last_plan", None))
            if terminated or truncated:
                self.recorder.end_episode(bool(info.get("is_success", False)))
                self._recording, self._done = False, True
        return obs, reward, terminated, truncated, info
