"""`bc` as a LeRobot policy.

BC: the same perception and RNN policy with no goal, trained on one task's expert demos (the paper trains one per
task).
"""

from __future__ import annotations

from lerobot_lfp.policies.bc.configuration_bc import BCConfig
from lerobot_lfp.policies.common.modeling_lfp import LfpPolicy


class BCPolicy(LfpPolicy):
    config_class = BCConfig
    name = "bc"

