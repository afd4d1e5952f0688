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
    """PlayRecipeConfig's recipe, with windows that may end close to their goal.

    lmp's windows start at least 17 frames before their goal, so no trained (state, goal) pair is the last 16 frames
    of an approach with the change it ends in as the goal, and without a plan gcbc's commands there stop short (the
    next command 3 mm higher than the operator's, 4-8 frames before a press). Windows from 2 frames (the chunk's
    actions past the goal stay out of the loss) give gcbc 68.8% against 56.5% on three seeds at 6,000 steps (buttons
    59 against 27 of 72); lmp ties with them (85.1 against 86.8% on two seeds) and keeps its windows, so the two
    differ by these two fields as well as the plan (results/recipe/trials/near_goal_windows.jsonl,
    docs/policies.md#defaults-and-why).
    """

    kappa_low: int = 2
    min_goal_offset: int = 1
