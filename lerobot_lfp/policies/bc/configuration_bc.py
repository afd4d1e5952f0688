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
    """Everything it needs is in LfpConfig."""
