"""Processors of `mtbc`: the shared lerobot_lfp pipeline (LeRobot's step names plus `lfp_stack_goal`)."""

from __future__ import annotations

import torch

from lerobot_lfp.policies.common.processor_lfp import PrePostProcessors, make_lfp_pre_post_processors
from lerobot_lfp.policies.mtbc.configuration_mtbc import MTBCConfig


def make_mtbc_pre_post_processors(
    config: MTBCConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> PrePostProcessors:
    return make_lfp_pre_post_processors(config, dataset_stats)
