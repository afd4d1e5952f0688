"""gymnasium ids: `lerobot_lfp/playground-<task>` for the 18 tasks, `all`, `play`, `chain` and `compound`."""

from __future__ import annotations

GYM_NAMESPACE = "lerobot_lfp"
ENTRY_POINT = "lerobot_lfp.envs.playground_env:PlaygroundEnv"
TASK_WRAPPER = "lerobot_lfp.envs.task_wrapper:ExposeTask"


def gym_id(task: str) -> str:
    return f"{GYM_NAMESPACE}/playground-{task}"


def register_gym_envs() -> None:
    import gymnasium as gym
    from gymnasium.envs.registration import WrapperSpec

    from lerobot_lfp.envs.playground_env import SPECIAL_TASKS
    from lerobot_lfp.envs.tasks import TASKS

    for task in (*TASKS, *SPECIAL_TASKS):
        if gym_id(task) not in gym.registry:
            gym.register(id=gym_id(task), entry_point=ENTRY_POINT, kwargs={"task": task},
                         additional_wrappers=(WrapperSpec("ExposeTask", TASK_WRAPPER, {}),))


register_gym_envs()
