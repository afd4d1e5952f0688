"""`gcbc` as a LeRobot policy.

Play-GCBC: goal-conditioned behaviour cloning pi(a_t | s_t, s_goal) on hindsight-relabelled play windows, the same
perception and RNN policy as lmp without the latent plan.
"""

from __future__ import annotations

from lerobot_lfp.policies.common.modeling_lfp import LfpPolicy
from lerobot_lfp.policies.gcbc.configuration_gcbc import GCBCConfig


class GCBCPolicy(LfpPolicy):
    config_class = GCBCConfig
    name = "gcbc"
    use_goal = True
