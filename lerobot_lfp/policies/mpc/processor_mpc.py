"""Processors of `mpc`: the shared lerobot_lfp pipeline (goal stacked onto the state, the raw end-effector pose kept
for the relative actions, the state normalised, actions left raw)."""

from __future__ import annotations

import torch

from lerobot_lfp.policies.common.processor_lfp import PrePostProcessors, make_lfp_pre_post_processors
from lerobot_lfp.policies.mpc.configuration_mpc import MPCConfig


def make_mpc_pre_post_processors(
    config: MPCConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> PrePostProcessors:
    return make_lfp_pre_post_processors(config, dataset_stats, raw_ee_pose=True)  # relative actions
