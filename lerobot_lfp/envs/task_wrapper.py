"""The outermost wrapper of every playground env made by `gym.make`.

LeRobot's rollout reads `env.envs[i].task_description` (the task string mtbc is conditioned on) without
unwrapping, and gymnasium 1.x wrappers (TimeLimit, OrderEnforcing) no longer forward attributes: without this
wrapper every policy would see the task "".
"""

from __future__ import annotations

import gymnasium as gym


class ExposeTask(gym.Wrapper, gym.utils.RecordConstructorArgs):
    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    @property
    def task_description(self) -> str:
        return self.env.unwrapped.task_description

    @property
    def task(self) -> str:
        """The env's configured task (one of the 18, `all` or `play`); LeRobot warns when it is not visible."""
        return self.env.unwrapped.task
