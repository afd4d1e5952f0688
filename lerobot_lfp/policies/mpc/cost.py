"""The planner's goal cost: a weighted squared distance of predicted states to the goal state.

Weights are given per state name prefix (`MPCConfig.cost_weights`) and resolved once against the dataset's
`observation.state` names into one weight per dimension, stored with the model.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch
from torch import Tensor


def state_weights(names: Sequence[str], weights: Mapping[str, float], default: float = 0.0) -> Tensor:
    """(D,) weight of each state dimension: that of the longest prefix in `weights` its name starts with, else
    `default`."""
    unknown = [p for p in weights if not any(n.startswith(p) for n in names)]
    if unknown:
        raise ValueError(f"cost_weights names {unknown}, which match none of observation.state's names {list(names)}")
    out = []
    for name in names:
        matches = [p for p in weights if name.startswith(p)]
        out.append(float(weights[max(matches, key=len)]) if matches else default)
    return torch.tensor(out, dtype=torch.float32)


def goal_cost(predicted: Tensor, goal: Tensor, weight: Tensor, terminal_weight: float) -> Tensor:
    """predicted (E, B, N, H, D) normalised states, goal (B, D) -> (B, N): the weighted squared distance summed
    over the steps (the last one `terminal_weight` times), averaged over the ensemble's members."""
    per_step = ((predicted - goal[None, :, None, None, :]) ** 2 * weight).sum(-1)  # (E, B, N, H)
    steps = torch.ones(per_step.shape[-1], dtype=per_step.dtype, device=per_step.device)
    steps[-1] = terminal_weight
    return (per_step * steps).sum(-1).mean(0)
