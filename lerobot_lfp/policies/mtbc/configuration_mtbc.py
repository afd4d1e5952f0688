"""Configuration of `--policy.type=mtbc`.

Multitask BC: the same perception and RNN policy conditioned on a task id (an embedding of the task name), trained
on the demos of all 18 tasks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs.policies import PreTrainedConfig

from lerobot_lfp.envs.tasks import TASKS
from lerobot_lfp.policies.common.configuration_lfp import LfpConfig


@PreTrainedConfig.register_subclass("mtbc")
@dataclass
class MTBCConfig(LfpConfig):
    # Absolute actions won bc's validation trials on the same demos (results/recipe/; mtbc not trialled apart).
    action_space: str = "absolute"
    task_names: tuple[str, ...] = field(default_factory=lambda: tuple(TASKS))  # task id = index here
    task_embedding_dim: int = 32
