"""A Gaussian mixture over a whole action chunk (robomimic's GMM head, made chunk-wide).

Why: play is multimodal (from one state and goal the operator may approach in several ways), and an MSE head
averages the modes: a hand that should go straight down onto a button instead cuts the corner and lands beside it.
The paper's per-dimension logistic mixture trains badly here (docs/policies.md#defaults-and-why); a mixture of a few
diagonal Gaussians, each a whole chunk of future actions, keeps the modes apart and stays easy to train. At run
time one component is chosen (the most likely, or drawn by weight) and its mean is the chunk.

Shapes: the head maps (..., width) to logits (..., M), means and log-stds (..., M, C), where C is the chunk's
continuous entries side by side (chunk_size x continuous dims).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import Tensor, nn

_LOG_2PI = math.log(2 * math.pi)


class GaussianMixtureParams(NamedTuple):
    logits: Tensor  # (..., M)
    means: Tensor  # (..., M, C)
    log_stds: Tensor  # (..., M, C)


class GaussianMixtureHead(nn.Module):
    """Linear map from features to a mixture of `num_components` diagonal Gaussians over `dim` values.

    Standard deviations are `min_std + softplus(.)`: the floor keeps a component from collapsing onto a single
    training target (the likelihood's run to infinity) and sets the finest precision the head is asked for.
    """

    def __init__(self, width: int, dim: int, num_components: int, min_std: float):
        super().__init__()
        if num_components < 1:
            raise ValueError(f"num_components must be >= 1, got {num_components}")
        if not min_std > 0:
            raise ValueError(f"min_std must be > 0, got {min_std}")
        self.dim, self.num_components, self.min_std = dim, num_components, min_std
        self.logits = nn.Linear(width, num_components)
        self.means = nn.Linear(width, num_components * dim)
        self.stds = nn.Linear(width, num_components * dim)
        nn.init.zeros_(self.logits.weight)  # equal weights at the start
        nn.init.zeros_(self.logits.bias)

    def forward(self, x: Tensor) -> GaussianMixtureParams:
        shape = (*x.shape[:-1], self.num_components, self.dim)
        std = self.min_std + nn.functional.softplus(self.stds(x).view(shape))
        return GaussianMixtureParams(self.logits(x), self.means(x).view(shape), std.log())


def gaussian_mixture_log_prob(params: GaussianMixtureParams, targets: Tensor, mask: Tensor | None = None) -> Tensor:
    """(...,) log density of `targets` (..., C); `mask` (..., C) bool leaves entries out of every component.

    The density of a chunk with masked entries is the marginal over the rest (a diagonal Gaussian's marginal
    drops those dims), so padded actions past a window's goal never shape the components.
    """
    if targets.shape != params.means.shape[:-2] + params.means.shape[-1:]:
        raise ValueError(f"targets have shape {tuple(targets.shape)}; the mixture expects "
                         f"{tuple(params.means.shape[:-2] + params.means.shape[-1:])}")
    z = (targets.unsqueeze(-2) - params.means) * torch.exp(-params.log_stds)
    per_entry = -0.5 * (z**2 + _LOG_2PI) - params.log_stds  # (..., M, C)
    if mask is not None:
        per_entry = per_entry * mask.unsqueeze(-2).to(per_entry.dtype)
    return torch.logsumexp(torch.log_softmax(params.logits, dim=-1) + per_entry.sum(-1), dim=-1)


def choose_component_mean(params: GaussianMixtureParams, how: str = "mode", temperature: float = 1.0,
                          generator: torch.Generator | None = None) -> Tensor:
    """(..., C): the mean of the most likely component ("mode") or of one drawn by weight ("sample")."""
    if how == "mode":
        index = params.logits.argmax(-1)
    elif how == "sample":
        if not temperature > 0:
            raise ValueError(f"temperature must be > 0, got {temperature}")
        probs = torch.softmax(params.logits / temperature, dim=-1)
        flat = probs.reshape(-1, probs.shape[-1])
        index = torch.multinomial(flat, 1, generator=generator).view(probs.shape[:-1])
    else:
        raise ValueError(f"how {how!r} is not 'mode' or 'sample'")
    gather = index[..., None, None].expand(*index.shape, 1, params.means.shape[-1])
    return params.means.gather(-2, gather).squeeze(-2)
