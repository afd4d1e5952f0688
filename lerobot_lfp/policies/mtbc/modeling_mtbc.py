"""`mtbc` as a LeRobot policy.

Multitask BC: the same perception and policy network conditioned on a task id (an embedding of the task name), trained
on the demos of all 18 tasks.
"""

from __future__ import annotations

from lerobot_lfp.policies.common.modeling_lfp import LfpPolicy
from lerobot_lfp.policies.mtbc.configuration_mtbc import MTBCConfig


class MTBCPolicy(LfpPolicy):
    config_class = MTBCConfig
    name = "mtbc"
    use_task = True
