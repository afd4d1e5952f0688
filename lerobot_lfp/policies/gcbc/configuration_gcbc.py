"""Configuration of `--policy.type=gcbc`.

Play-GCBC: goal-conditioned behaviour cloning pi(a_t | s_t, s_goal) on hindsight-relabelled play windows, the same
perception and RNN policy as lmp without the latent plan.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs.policies import PreTrainedConfig

from lerobot_lfp.policies.common.configuration_lfp import LfpConfig


@PreTrainedConfig.register_subclass("gcbc")
@dataclass
class GCBCConfig(LfpConfig):
    """Everything it needs is in LfpConfig."""
