"""Configuration of `--policy.type=gcbc`.

Play-GCBC: goal-conditioned behaviour cloning pi(a_t | s_t, s_goal) on hindsight-relabelled play windows, the same
perception and policy network as lmp without the latent plan.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs.policies import PreTrainedConfig

from lerobot_lfp.policies.common.configuration_lfp import PlayRecipeConfig


@PreTrainedConfig.register_subclass("gcbc")
@dataclass
class GCBCConfig(PlayRecipeConfig):
    """Everything it needs is in PlayRecipeConfig and LfpConfig."""

