"""Configuration of `--policy.type=bc`.

BC: the same perception and policy network with no goal, trained on one task's expert demos (the paper trains one per
task).
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs.policies import PreTrainedConfig

from lerobot_lfp.policies.common.configuration_lfp import DemoRecipeConfig


@PreTrainedConfig.register_subclass("bc")
@dataclass
class BCConfig(DemoRecipeConfig):
    """`task`: the one task this policy was trained for (evaluation runs it there); None if not recorded."""

    task: str | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.task is not None:
            from lerobot_lfp.envs.tasks import check_task_name

            check_task_name(self.task)
