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

    Twenty-first session (results/recipe/README.md): lmp's windows start at least 17 frames before their goal, so no
    trained (state, goal) pair is the last 16 frames of an approach with the change it ends in as the goal, and
    without a plan gcbc's commands there stop short (the next command 3 mm higher than the operator's, 4-8 frames
    before a press). Windows from 2 frames (the chunk's actions past the goal stay out of the loss) gave gcbc 68.8%
    against 56.5% on three seeds at 6,000 steps (buttons 59 against 27 of 72); lmp tied with them (85.1 against
    86.8% on two seeds) and keeps its windows, so the two differ by these two fields as well as the plan. At the
    study's 30,000 steps the gain was gone (validation level, test 65.3 against 70.3%: results/state/NOTES.md).

    Twenty-second session: at the recipe's constant 1e-3 gcbc's validation wandered over a long run while lmp's
    climbed. A cosine schedule (2% warm-up, then down to 1% of the rate at the run's last step, however long the run)
    gave 79.4% against 73.4% at 15,000 steps on three seeds (+4.9, +10.4, +2.8). It was gcbc's alone until the
    twenty-fifth session; now PlayRecipeConfig's (lr_schedule), so lmp has it too.
    """

    kappa_low: int = 2
    min_goal_offset: int = 1
