"""Configuration of `--policy.type=mtbc`.

Multitask BC: the same perception and policy network conditioned on a task id (an embedding of the task name), trained
on the demos of all 18 tasks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs.policies import PreTrainedConfig

from lerobot_lfp.envs.tasks import TASKS
from lerobot_lfp.policies.common.configuration_lfp import DemoRecipeConfig


@PreTrainedConfig.register_subclass("mtbc")
@dataclass
class MTBCConfig(DemoRecipeConfig):
    task_names: tuple[str, ...] = field(default_factory=lambda: tuple(TASKS))  # task id = index here
    task_embedding_dim: int = 32
