"""Configuration of `--policy.type=bc`.

BC: the same perception and RNN policy with no goal, trained on one task's expert demos (the paper trains one per
task).
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs.policies import PreTrainedConfig

from lerobot_lfp.policies.common.configuration_lfp import LfpConfig


@PreTrainedConfig.register_subclass("bc")
@dataclass
class BCConfig(LfpConfig):
    """`task`: the one task this policy was trained for (evaluation runs it there); None if not recorded."""

    # Absolute actions won bc's validation trials on demos (results/recipe/: 65% vs 27.5% relative on grasp_lift).
    action_space: str = "absolute"
    task: str | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.task is not None:
            from lerobot_lfp.envs.tasks import check_task_name

            check_task_name(self.task)
