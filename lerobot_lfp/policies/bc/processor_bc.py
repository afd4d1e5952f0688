"""Processors of `bc`: the shared lerobot_lfp pipeline (LeRobot's step names plus `lfp_stack_goal`)."""

from __future__ import annotations

import torch

from lerobot_lfp.policies.bc.configuration_bc import BCConfig
from lerobot_lfp.policies.common.processor_lfp import PrePostProcessors, make_lfp_pre_post_processors


def make_bc_pre_post_processors(
    config: BCConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> PrePostProcessors:
    return make_lfp_pre_post_processors(config, dataset_stats)
