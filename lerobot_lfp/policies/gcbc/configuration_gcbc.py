"""Configuration of `--policy.type=gcbc`.

Play-GCBC: goal-conditioned behaviour cloning pi(a_t | s_t, s_goal) on hindsight-relabelled play windows, the same
perception and policy network as lmp without the latent plan.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs.policies import PreTrainedConfig

from lerobot_lfp.policies.common.configuration_lfp import LfpConfig


@PreTrainedConfig.register_subclass("gcbc")
@dataclass
class GCBCConfig(LfpConfig):
    """Everything else it needs is in LfpConfig."""

    # The play recipe that won results/recipe/'s head-to-head on validation cases (gcbc, 144 episodes, 2 seeds: 12-21
    # points ahead of the RNN at 6k and 9k steps, tied at 3k): an MLP policy network fed goal - state,
    # chunks of 16 actions executed whole, trained on steps at least 16 steps before their goal. lmp shares it so
    # that lmp and gcbc differ only by the plan. configs/*_paper.json and *_pixels.json keep the paper's RNN.
    policy_network: str = "mlp"
    goal_state_difference: bool = True
    chunk_size: int = 16
    n_action_steps: int = 16
    kappa_low: int = 17
    min_goal_offset: int = 16
