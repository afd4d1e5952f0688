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
    """lmp's play recipe with one difference besides the plan: the action head.

    Without a plan nothing tells gcbc which of play's ways to a goal it is on, and the MSE head averages them (the
    hand stops short of a button). A mixture of 5 Gaussians over each chunk keeps them apart: 63.9% against MSE's
    49.3% over three training seeds (6,000 steps, the study's play, 144 validation episodes each; buttons 67 of 72
    against 17; results/recipe/, seventeenth session). lmp with the same head lost (62.5% against 78.2% on two
    seeds): its plan already picks the mode, so lmp keeps MSE. The mixture's targets are the reach-scaled offsets
    (`relative_targets="reach"`) and its log density is not weighted up like MSE (weight 1: sixth session).
    """

    action_head: str = "gmm"
    relative_targets: str = "reach"
    continuous_loss_weight: float = 1.0
