"""The cross-entropy method over action sequences, batched over episodes, warm-started between control steps.

Actions are planned in [-1, 1] per dimension (the codec's relative units), so staying inside the env's bounds is
a clamp. `cost(actions) -> (B, N)` scores N candidate sequences (B, N, H, A) of each episode.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import Tensor


def cem_plan(cost: Callable[[Tensor], Tensor], mean: Tensor, std: float, iterations: int, samples: int,
             elites: int, min_std: float, generator: torch.Generator | None = None,
             first: Tensor | None = None) -> tuple[Tensor, Tensor]:
    """Refine `mean` (B, H, A) for `iterations` rounds: (the cheapest sequence of the last round, the final mean).

    Each round draws `samples` sequences around the current Gaussian (the mean itself is always one of them), keeps
    the `elites` cheapest and refits the Gaussian to them. `first` (B, M, H, A), when given, replaces the first
    round's draws: proposals from elsewhere (a plan prior) scored beside the mean.
    """
    b, h, a = mean.shape
    sd = torch.full_like(mean, std)
    best = mean
    for i in range(iterations):
        if i == 0 and first is not None:
            candidates = torch.cat([mean[:, None], first], dim=1).clamp(-1.0, 1.0)
        else:
            noise = torch.randn(b, samples, h, a, generator=generator, dtype=mean.dtype, device=mean.device)
            noise[:, 0] = 0.0  # the current mean competes too
            candidates = (mean[:, None] + sd[:, None] * noise).clamp(-1.0, 1.0)
        costs = cost(candidates)  # (B, N)
        order = costs.argsort(dim=1)[:, :elites]
        elite = candidates.gather(1, order[:, :, None, None].expand(-1, -1, h, a))
        mean, sd = elite.mean(1), elite.std(1).clamp(min=min_std)
        best = elite[:, 0]
    return best, mean


def shift(plan: Tensor, steps: int) -> Tensor:
    """The plan `steps` control steps later: drop the executed actions, repeat the last one at the end."""
    if steps <= 0:
        return plan
    tail = plan[:, -1:].expand(-1, min(steps, plan.shape[1]), -1)
    return torch.cat([plan[:, steps:], tail], dim=1)
